// Executes a plan in simulation: each action starts when its time comes and its preconditions
// hold in the knowledge base, runs its controller in the Simbody scene, and on success applies
// its effects to the knowledge base (incrementally). What the robot senses (the weight at the
// wrist, a product not where it should be, an action that overruns) is told to the knowledge
// base; when the derived goals no longer match the plan, the rest is replanned from the state.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "planner/plan.h"
#include "reasoner/diagnostics.h"
#include "reasoner/knowledge/store.h"

namespace restock::simulator::dispatch {

/// Differences between the world as listed and as it is, injected for a run (a YAML file).
struct Scenario {
  std::string file;
  std::map<std::string, double> true_mass_kg;  // a product that weighs other than its listed weight
  std::set<std::string> missing;               // listed but not delivered
  double weighing_noise_kg = 0.002;            // standard deviation of the wrist scale
  unsigned seed = 1;                           // of the noise: runs are reproducible
  double pose_noise_m = 0;                     // error of the product locator (until perception)
};

/// Reads a scenario file: {true_mass_kg: {tag: kg}, missing: [tag], weighing_noise_kg, seed}.
std::optional<Scenario> load_scenario(const std::string& path, reasoner::Diagnostics& diag);

struct ExecuteOptions {
  double control_period_s = 0.1;     // at least this often the dispatcher looks (phases end exactly)
  double weigh_period_s = 0.02;      // the wrist is read this often while weighing
  double trajectory_period_s = 0.1;  // trajectory.csv rows
  int max_replans = 3;
  double overrun_fraction = 0.10;  // an action this much longer than planned (and 0.5 s) is reported
  double plan_time_limit_s = 10;   // CPU seconds per replan
  // semi-explicit-euler2 (Simbody's error-controlled semi-explicit Euler) is
  // the fastest of Simbody's integrators on this scene at the same tool and weighing accuracy
  // (tests/benchmarks/sim/run.py); also rk-merson, rk3, rk-feldberg, verlet, cpodes.
  std::string integrator = "semi-explicit-euler2";
  double accuracy = 1e-3;                            // the integrator's relative accuracy
  std::string run_dir;                               // where trajectory.csv, log.txt and frames/ go ("" : nowhere)
  bool maps = true;                                  // a top-down map PNG after each action
  std::function<void(const std::string&)> progress;  // one line per action
};

/// One executed action.
struct ActionRecord {
  std::string robot, text;  // "(pick robot1 cube_8 stock_table wp_table_1)"
  std::string action;
  std::vector<std::string> args;
  double planned_start_s = 0, planned_duration_s = 0;
  double start_s = 0, end_s = 0;
  std::string outcome;  // "ok" or what went wrong
  std::vector<std::string> changed_facts;
};

struct ProductFinal {
  std::string tag, place;  // a table, "floor", "held", "stock" (never moved: not in the scene) or "unknown"
  double x_m = 0, y_m = 0, z_m = 0;
  bool resting = false;
};

struct ExecutionResult {
  bool completed = false;  // every goal reached
  std::string stop_reason;
  std::vector<ActionRecord> actions;
  std::vector<std::string> log;  // log.txt's lines
  std::vector<ProductFinal> products;
  std::vector<planner::Plan> plans;  // the first plan and each replan (times in simulation time)
  int replans = 0;
  double sim_seconds = 0, wall_seconds = 0;
  double max_tcp_error_m = 0;  // the largest distance of the tool from its target at a grasp or release
};

/// The integrators ExecuteOptions::integrator may name.
std::vector<std::string> integrator_names();

/// Runs `plan` (the plan for the store's current goals) on a simulation of the store's world.
/// Errors that prevent a simulation at all (a robot file that does not load, a table out of
/// reach, deliveries that do not fit on the delivery table) are in diag and give nullopt.
std::optional<ExecutionResult> execute(knowledge::Store& store, const planner::Plan& plan, const Scenario& scenario,
                                       const ExecuteOptions& options, reasoner::Diagnostics& diag);

}  // namespace restock::simulator::dispatch
