// Plan shortening after the search: an agent's two transitions in a row (a move to b, then b to
// c) become one (a to c) when the task has such an action and it is shorter, and the steps are
// then scheduled as early as their order allows. The goal agenda plans part after part, and a part
// planned alone may route its agent through a waypoint the next part did not need; on a store of
// 1,000 products with one robot that was half of the ways back.
#pragma once

#include <functional>
#include <optional>

#include "planner/plan.h"
#include "planner/task.h"

namespace restock::planner {

struct ShortcutStats {
  std::size_t merged = 0;  // pairs of transitions replaced by one
};

/// A shorter plan of the task, or nullopt when none is found (or the plan has what this does not
/// handle: timed literals, actions that stretch). The plan returned is checked against the ground
/// task (every condition, invariant and the goal) before it is returned. `out_of_time` (may be
/// empty) stops the scheduling rounds: the plan is then left as it is.
std::optional<Plan> shortcut_plan(const GroundTask& task, const Plan& plan, double epsilon,
                                  const std::function<bool()>& out_of_time, ShortcutStats* stats = nullptr);

}  // namespace restock::planner
