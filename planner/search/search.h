// Forward-chaining temporal search over snap actions, with a simple temporal network deciding
// when each step happens (POPF's approach): steps that interfere are ordered epsilon apart,
// the end of an action keeps its duration to its start, everything else may overlap.
// Enforced hill-climbing on the relaxed plan heuristic with helpful actions, then greedy
// best-first search if it fails; after the first plan, weighted A* on makespan while time allows.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "planner/plan.h"
#include "planner/task.h"

namespace restock::planner {

struct SearchOptions {
  double time_limit_s = 10.0;  // seconds of CPU, including the improvement phase
  double epsilon = 0.001;
  bool anytime = true;   // keep improving makespan after the first plan
  bool agenda = true;    // plan many independent goals part after part first
  bool symmetry = true;  // expand one of the successors that differ by interchangeable objects
  // A lower bound on every plan's makespan that the caller proved for this task (e.g.
  // store_makespan_bound); the search reports the larger of it and its own, and stops improving
  // at it. 0: none.
  double known_bound = 0;
  double patience_s = 0.5;  // an improvement round gives up after max(this, 16 x first-plan time)
  std::function<void(const std::string&)> progress;  // progress lines (stderr), may be empty
  // False in a process that ends after the search (restock plan, run): the search's stores are left
  // to the process's exit, since freeing millions of nodes can take seconds past the time limit.
  bool free_memory = true;
};

struct SearchStats {
  std::size_t expanded = 0, evaluated = 0, generated = 0;
  double search_s = 0, first_plan_s = 0;
  std::size_t plans_found = 0;
  int initial_h = 0;
  std::size_t symmetric_groups = 0, symmetric_objects = 0;  // interchangeable objects found
  std::size_t symmetric_pruned = 0;                         // successors not generated for them
  // The goal agenda (when it planned): its parts, and how many had been planned when it stopped.
  std::size_t agenda_parts = 0, agenda_parts_planned = 0;
};

enum class SearchOutcome { Solved, Unsolvable, TimedOut };

struct SearchResult {
  SearchOutcome outcome = SearchOutcome::Unsolvable;
  Plan plan;
  double makespan = 0;
  // A lower bound on the makespan of every plan (0 when none is known); at most the makespan found.
  double makespan_bound = 0;
  SearchStats stats;
  bool exhausted = false;  // the whole reachable space was searched (unsolvable is proven)
  // The plan as searched, when `plan` is its shortening (search/shortcut.h): what to fall back to
  // should the validator disagree with the shortening's own check.
  std::optional<Plan> unshortened;
};

SearchResult search(const GroundTask& task, const SearchOptions& options);

/// A lower bound on the makespan of any plan of the task: the earliest time the temporal
/// relaxation reaches the goal from the initial state (0 when durations depend on the state).
double makespan_lower_bound(const GroundTask& task, double epsilon);

/// Asks the running search to stop as if its time were up: it returns the best plan it has. Safe to
/// call from a signal handler (SIGXCPU, when a CPU limit is reached); after it, the search leaves
/// its memory to the ending process instead of freeing it.
void request_stop();

}  // namespace restock::planner
