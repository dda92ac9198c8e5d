// A plan as a picture: an SVG Gantt chart with one row per robot, one bar per action, labelled
// with the action and its product and coloured by the kind of action.
#pragma once

#include <set>
#include <string>

#include "planner/plan.h"

namespace restock::queries {

/// `robots` name the rows (an action belongs to the first robot among its arguments; actions of
/// no robot get a row of their own); `products` are the arguments worth naming on a bar. With
/// `executed` (the actions as the simulated robot carried them out), each row shows the planned
/// bars above and the executed ones in a thin lane below.
std::string gantt_svg(const planner::Plan& plan, const std::vector<std::string>& robots,
                      const std::set<std::string>& products, const std::string& title,
                      const planner::Plan* executed = nullptr);

}  // namespace restock::queries
