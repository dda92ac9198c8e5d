// `restock plan DOMAIN PROBLEM [--time-limit SECONDS] [--out PLANFILE]`: the temporal planner.
// The plan goes to standard output in the IPC format; statistics and progress to standard error.
#include <algorithm>
#include <cmath>
#include <csignal>
#include <ctime>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "planner/ground/grounder.h"
#include "planner/kb_problem.h"
#include "planner/pddl/parser.h"
#include "planner/plan.h"
#include "planner/solve.h"
#include "planner/store_bound.h"
#include "queries/commands.h"
#include "reasoner/knowledge/store.h"

namespace restock::queries {

namespace {

struct PlanOptions {
  std::string domain, problem, out;
  double time_limit = 10;
  bool first = false;
  bool no_symmetry = false;
  bool quiet = false;
  // Plan-from-query.
  std::string query, store, style = "clean", write_problem;
};

}  // namespace

int report_solution(const planner::Solution& s, double time_limit, bool quiet) {
  if (!quiet) {
    std::cerr << fmt::format("restock plan: grounded {} actions ({} lifted), {} atoms, {} fluents in {:.3f} s\n",
                             s.grounding.ground_actions, s.grounding.lifted_actions, s.atoms, s.fluents,
                             s.grounding.seconds);
    std::cerr << fmt::format("restock plan: expanded {} states, evaluated {}, search {:.3f} s", s.search.expanded,
                             s.search.evaluated, s.search.search_s);
    if (s.search.plans_found > 0)
      std::cerr << fmt::format(" (first plan {:.3f} s, {} plans)", s.search.first_plan_s, s.search.plans_found);
    std::cerr << fmt::format(", initial h {}\n", s.search.initial_h);
    if (s.search.symmetric_groups > 0)
      std::cerr << fmt::format(
          "restock plan: {} interchangeable objects in {} groups, {} symmetric successors not generated\n",
          s.search.symmetric_objects, s.search.symmetric_groups, s.search.symmetric_pruned);
  }
  switch (s.outcome) {
    case planner::SearchOutcome::Solved: break;
    case planner::SearchOutcome::TimedOut: {
      std::cerr << fmt::format("restock plan: time-out after {:g} s of CPU: no plan found{}\n", time_limit,
                               s.never_apply.empty() ? "" : " (the actions above never apply)");
      // What was reached, and a limit that would likely do: the agenda's pace over what is left.
      double suggest = 3 * time_limit;
      // (What was reached is statistics: -q leaves it out; the suggestion stays.)
      const auto& st = s.search;
      if (st.agenda_parts > 0) {
        if (!quiet)
          std::cerr << fmt::format(
              "restock plan: reached: the goal agenda had planned {} of {} parts ({} states expanded)\n",
              st.agenda_parts_planned, st.agenda_parts, st.expanded);
        if (st.agenda_parts_planned > 0)
          suggest = std::max(suggest, 1.5 * time_limit * static_cast<double>(st.agenda_parts) /
                                          static_cast<double>(st.agenda_parts_planned));
      } else if (!quiet) {
        std::cerr << fmt::format("restock plan: reached: {} states expanded, {} evaluated\n", st.expanded,
                                 st.evaluated);
      }
      std::cerr << fmt::format("restock plan: try a larger --time-limit, e.g. --time-limit {:.0f}\n",
                               std::ceil(suggest));
      return kTimeOut;
    }
    case planner::SearchOutcome::Unsolvable:
      if (!s.unreachable_goals.empty()) {
        std::cerr << "restock plan: no plan: goals no plan can reach, even ignoring delete effects:\n";
        for (const auto& [atom, why] : s.unreachable_goals) std::cerr << "  " << atom << ": " << why << "\n";
      } else if (!s.never_apply.empty()) {
        std::cerr << "restock plan: no plan: the search space is exhausted, and the actions above never apply\n";
      } else {
        std::cerr << "restock plan: no plan: the search space is exhausted\n";
      }
      return kNoPlan;
  }
  if (!s.validation.valid) {
    std::cerr << "restock plan: internal error: the plan found does not validate:\n" << s.validation.summary();
    std::cerr << planner::format_plan(s.plan);
    return kInvalidPlan;
  }
  return kOk;
}

void prepare_last_search(planner::SearchOptions& options) {
  options.free_memory = false;
  std::signal(SIGXCPU, [](int) { planner::request_stop(); });
}

namespace {

int run_plan(const PlanOptions& o) {
  reasoner::Diagnostics diag;
  planner::pddl::Domain domain;
  planner::pddl::Problem problem;
  bool ok;
  double known_bound = 0;
  if (!o.query.empty()) {
    // The goals come from the knowledge base: the query's answers, with the derived facts.
    if (!o.domain.empty() || !o.problem.empty()) {
      std::cerr << "restock plan: give either DOMAIN PROBLEM or --query, not both\n";
      return kUsageError;
    }
    planner::DomainStyle style;
    if (!planner::parse_domain_style(o.style, style)) {
      std::cerr << "restock plan: unknown domain '" << o.style << "' (clean or popf-style)\n";
      return kUsageError;
    }
    std::clock_t kb_started = std::clock();
    auto store = knowledge::Store::open(o.store.empty() ? knowledge::Store::default_location() : o.store, diag);
    std::cerr << diag.format_all();
    diag.clear();
    if (!store) return kInputError;
    auto generated = planner::problem_from_query(*store, o.query, style, diag);
    std::cerr << diag.format_all();
    diag.clear();
    if (!generated) return kInputError;
    if (!o.quiet)
      std::cerr << fmt::format("restock plan: knowledge base of store '{}': {} goals in {:.3f} s\n", store->name(),
                               generated->goals.size(),
                               static_cast<double>(std::clock() - kb_started) / CLOCKS_PER_SEC);
    for (const auto& [product, why] : generated->skipped)
      std::cerr << "restock plan: not planned: '" << product << "': " << why << "\n";
    if (!o.write_problem.empty()) {
      std::ofstream file(o.write_problem);
      if (!file) {
        std::cerr << "restock plan: cannot write '" << o.write_problem << "'\n";
        return kInputError;
      }
      file << generated->pddl;
    }
    ok = planner::read_task(planner::domain_file(style),
                            o.write_problem.empty() ? "<generated problem>" : o.write_problem, &generated->pddl, domain,
                            problem, diag);
    // Our own domain: the store's bound (what no schedule avoids) tells how good the plan is.
    if (ok && style == planner::DomainStyle::Clean) known_bound = planner::store_makespan_bound(problem);
  } else {
    if (o.domain.empty() || o.problem.empty()) {
      std::cerr << "restock plan: give DOMAIN and PROBLEM files, or --query QUERY (see --help)\n";
      return kUsageError;
    }
    ok = planner::read_task(o.domain, o.problem, nullptr, domain, problem, diag);
  }
  std::cerr << diag.format_all();
  if (!ok) return kInputError;
  diag.clear();
  planner::SearchOptions options;
  // The limit is the whole command's: what reading (and the knowledge base) took is spent.
  options.time_limit_s = std::max(0.01, o.time_limit - static_cast<double>(std::clock()) / CLOCKS_PER_SEC);
  options.anytime = !o.first;
  options.symmetry = !o.no_symmetry;
  options.known_bound = known_bound;
  if (!o.quiet) options.progress = [](const std::string& line) { std::cerr << "restock plan: " << line << "\n"; };
  prepare_last_search(options);
  auto solution = planner::solve(domain, problem, options, diag);
  std::cerr << diag.format_all();
  if (!solution) return kInputError;
  int status = report_solution(*solution, o.time_limit, o.quiet);
  if (status != kOk) return status;
  std::string text = planner::format_plan(solution->plan);
  std::cout << text;
  if (!o.out.empty()) {
    std::ofstream file(o.out);
    if (!file) {
      std::cerr << "restock plan: cannot write '" << o.out << "'\n";
      return kInputError;
    }
    file << text;
  }
  if (!o.quiet)
    std::cerr << fmt::format("restock plan: makespan {:.3f}, {} actions, valid\n", solution->makespan,
                             solution->plan.steps.size());
  if (!o.quiet && solution->makespan_bound > 0)
    std::cerr << fmt::format("restock plan: makespan bound {:.3f}, gap {:.1f}%\n", solution->makespan_bound,
                             solution->gap_percent());
  return kOk;
}

}  // namespace

Runner add_plan_command(CLI::App& app) {
  auto o = std::make_shared<PlanOptions>();
  CLI::App* cmd = app.add_subcommand("plan", "Solve a PDDL 2.1 temporal planning problem");
  cmd->add_option("domain", o->domain, "Domain file (.pddl)")->check(CLI::ExistingFile);
  cmd->add_option("problem", o->problem, "Problem file (.pddl)")->check(CLI::ExistingFile);
  cmd->add_option("--query", o->query,
                  "Plan for the answers of a knowledge-base query, e.g. 'store_in(P, T)' (product, table)");
  cmd->add_option("--store", o->store, "With --query: the store folder (default: the shipped default store)");
  cmd->add_option("--domain", o->style, "With --query: clean or popf-style (the report's domain)")
      ->capture_default_str();
  cmd->add_option("--write-problem", o->write_problem, "With --query: keep the generated problem in this file");
  cmd->add_option("--time-limit", o->time_limit, "Seconds of CPU for grounding and search, improvement included")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out", o->out, "Also write the plan to this file");
  cmd->add_flag("--first", o->first, "Stop at the first plan (no makespan improvement)");
  cmd->add_flag("--no-symmetry", o->no_symmetry,
                "Expand every successor, also those that differ only by interchangeable objects");
  cmd->add_flag("-q,--quiet", o->quiet, "No statistics or progress on standard error");
  return [cmd, o]() -> int {
    if (!cmd->parsed()) return -1;
    return run_plan(*o);
  };
}

}  // namespace restock::queries
