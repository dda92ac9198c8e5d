// Temporal plans in the IPC format: `0.000: (move robot1 wp0 wp_table_1)  [10.000]`.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "reasoner/diagnostics.h"

namespace restock::planner {

struct PlanStep {
  double time = 0;
  std::string action;
  std::vector<std::string> args;
  double duration = 0;                // 0 for instantaneous actions
  bool duration_given = true;         // false when a plan file's step has no `[DURATION]`
  reasoner::SourceLocation location;  // where it was read from, when parsed
};

struct Plan {
  std::vector<PlanStep> steps;
  double makespan() const;
};

/// Reads a plan file: one step per line, `;` comments, blank lines ignored.
bool parse_plan_file(const std::string& path, Plan& out, reasoner::Diagnostics& diag);
bool parse_plan_string(const std::string& text, const std::string& name, Plan& out, reasoner::Diagnostics& diag);
/// Writes steps in start-time order, times with three decimals.
std::string format_plan(const Plan& plan);

}  // namespace restock::planner
