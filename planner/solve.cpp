#include "planner/solve.h"

#include <algorithm>
#include <ctime>

#include "planner/pddl/parser.h"

namespace restock::planner {

std::optional<Solution> solve(const pddl::Domain& domain, const pddl::Problem& problem, const SearchOptions& options,
                              reasoner::Diagnostics& diag) {
  Solution s;
  std::clock_t started = std::clock();
  auto task = ground(domain, problem, diag, &s.grounding);
  if (!task) return std::nullopt;
  // The time limit covers grounding too.
  SearchOptions search_options = options;
  double grounding_s = static_cast<double>(std::clock() - started) / CLOCKS_PER_SEC;
  search_options.time_limit_s = std::max(options.time_limit_s - grounding_s, 0.0);
  s.atoms = task->atom_names.size();
  s.fluents = task->fluent_names.size();
  s.unreachable_goals = task->unreachable_goals;
  auto result = search(*task, search_options);
  s.outcome = result.outcome;
  s.search = result.stats;
  s.makespan_bound = result.makespan_bound;
  if (result.outcome == SearchOutcome::Solved) {
    s.plan = std::move(result.plan);
    s.makespan = result.makespan;
    // Every plan is checked by the validator, which shares no code with the grounder or search.
    s.validation = validate(domain, problem, s.plan);
  }
  return s;
}

bool read_task(const std::string& domain_path, const std::string& problem_path, const std::string* problem_text,
               pddl::Domain& domain, pddl::Problem& problem, reasoner::Diagnostics& diag) {
  bool ok = pddl::parse_domain_file(domain_path, domain, diag);
  ok = (problem_text ? pddl::parse_problem_string(*problem_text, problem_path, problem, diag)
                     : pddl::parse_problem_file(problem_path, problem, diag)) &&
       ok;
  return ok && pddl::check_domain(domain, diag) && pddl::check_problem(domain, problem, diag);
}

}  // namespace restock::planner
