#include "planner/solve.h"

#include <algorithm>
#include <ctime>

#include "planner/pddl/parser.h"

namespace restock::planner {

namespace {

/// Names the actions (or groundings) that can never start, at their location: errors when the
/// search proved there is no plan (they are why, or part of it), otherwise (a plan, or a time-out
/// that proves nothing) warnings for the model's own errors only (a negative duration, a division
/// by zero).
void report_actions_that_never_apply(const pddl::Domain& domain, const GroundTask& task, bool solved, Solution& s,
                                     reasoner::Diagnostics& diag) {
  auto report = [&](const reasoner::SourceLocation& at, const std::string& message) {
    if (solved)
      diag.warning(at, message);
    else
      diag.error(at, message);
  };
  if (!solved) {
    for (const auto& d : domain.defects) {
      report(d.location, d.reason);
      s.never_apply.push_back(d.action);
    }
  }
  for (const auto& l : task.left_out) {
    if (solved && !l.model_error) continue;
    std::string message = "action '" + l.action + "': " + std::to_string(l.groundings) +
                          (l.groundings == 1 ? " grounding never applies: " : " groundings never apply: ");
    message += l.examples.front();
    for (std::size_t i = 1; i < l.examples.size(); ++i)
      message += (i == 1 ? "; also " : ", ") + l.examples[i].substr(0, l.examples[i].find(':'));
    if (l.groundings > l.examples.size())
      message += " and " + std::to_string(l.groundings - l.examples.size()) + " more";
    report(l.where, message);
    s.never_apply.push_back(l.action);
  }
}

}  // namespace

std::optional<Solution> solve(const pddl::Domain& domain, const pddl::Problem& problem, const SearchOptions& options,
                              reasoner::Diagnostics& diag) {
  Solution s;
  std::clock_t started = std::clock();
  auto task = ground(domain, problem, diag, &s.grounding);
  if (!task) return std::nullopt;
  // The time limit covers grounding and the validation after the search too: the search stops a
  // little early (8% of the limit, at most 2 s) so that checking a plan of 40,000 steps (0.6 s)
  // ends within it.
  SearchOptions search_options = options;
  double grounding_s = static_cast<double>(std::clock() - started) / CLOCKS_PER_SEC;
  const double validation_reserve = std::min(0.08 * options.time_limit_s, 2.0);
  search_options.time_limit_s = std::max(options.time_limit_s - grounding_s - validation_reserve, 0.0);
  s.atoms = task->atom_names.size();
  s.fluents = task->fluent_names.size();
  s.unreachable_goals = task->unreachable_goals;
  auto result = search(*task, search_options);
  s.outcome = result.outcome;
  report_actions_that_never_apply(domain, *task, result.outcome != SearchOutcome::Unsolvable, s, diag);
  s.search = result.stats;
  s.makespan_bound = result.makespan_bound;
  if (result.outcome == SearchOutcome::Solved) {
    s.plan = std::move(result.plan);
    s.makespan = result.makespan;
    // Every plan is checked by the validator, which shares no code with the grounder or search.
    s.validation = validate(domain, problem, s.plan);
    if (!s.validation.valid && result.unshortened) {
      diag.warning(
          {}, "the shortened plan does not validate (" + s.validation.summary() + "); the plan as searched is used");
      s.plan = std::move(*result.unshortened);
      s.makespan = s.plan.makespan();
      s.validation = validate(domain, problem, s.plan);
    }
  }
  return s;
}

bool read_task(const std::string& domain_path, const std::string& problem_path, const std::string* problem_text,
               pddl::Domain& domain, pddl::Problem& problem, reasoner::Diagnostics& diag) {
  bool ok = pddl::parse_domain_file(domain_path, domain, diag);
  ok = (problem_text ? pddl::parse_problem_string(*problem_text, problem_path, problem, diag)
                     : pddl::parse_problem_file(problem_path, problem, diag)) &&
       ok;
  return ok && pddl::check_domain(domain, diag, &domain.defects) && pddl::check_problem(domain, problem, diag);
}

}  // namespace restock::planner
