// The planner as one call: ground, search, validate.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "planner/ground/grounder.h"
#include "planner/pddl/ast.h"
#include "planner/plan.h"
#include "planner/search/search.h"
#include "planner/validate/validator.h"
#include "reasoner/diagnostics.h"

namespace restock::planner {

struct Solution {
  SearchOutcome outcome = SearchOutcome::Unsolvable;
  Plan plan;
  double makespan = 0;
  // A lower bound on every plan's makespan (0 when none is known): the plan is within
  // gap_percent() of the best possible.
  double makespan_bound = 0;
  SearchStats search;
  GroundingStats grounding;
  std::size_t atoms = 0, fluents = 0;
  ValidationReport validation;                                         // of the plan, when one was found
  std::vector<std::pair<std::string, std::string>> unreachable_goals;  // goal atom, why
  // Actions that never apply (a type mismatch in a condition) or some of whose groundings never
  // do (a negative or undefined duration): reported in diag, as errors when no plan was found.
  std::vector<std::string> never_apply;
  double gap_percent() const { return makespan_bound > 0 ? 100.0 * (makespan / makespan_bound - 1.0) : -1.0; }
  bool valid() const { return outcome == SearchOutcome::Solved && validation.valid; }
};

/// Grounds and solves a checked domain and problem, and validates the plan found. nullopt when
/// grounding fails (messages in diag).
std::optional<Solution> solve(const pddl::Domain& domain, const pddl::Problem& problem, const SearchOptions& options,
                              reasoner::Diagnostics& diag);

/// Reads and checks a domain and a problem (from files, or the problem from text).
bool read_task(const std::string& domain_path, const std::string& problem_path, const std::string* problem_text,
               pddl::Domain& domain, pddl::Problem& problem, reasoner::Diagnostics& diag);

}  // namespace restock::planner
