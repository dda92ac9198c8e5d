// Executes a plan in simulation: each action starts when its time comes and its preconditions
// hold in the knowledge base, runs its controller in the Simbody scene, and on success applies
// its effects to the knowledge base (incrementally). What the robot senses (the weight at the
// wrist, a product not where it should be, an action that overruns) is told to the knowledge
// base; when the derived goals no longer match the plan, the rest is replanned from the state.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "planner/plan.h"
#include "reasoner/diagnostics.h"
#include "reasoner/knowledge/store.h"
#include "simulator/perception/odometry.h"

namespace restock::simulator::dispatch {

/// Differences between the world as listed and as it is, injected for a run (a YAML file).
struct Scenario {
  std::string file;
  std::map<std::string, double> true_mass_kg;  // a product that weighs other than its listed weight
  std::set<std::string> missing;               // listed but not delivered
  std::vector<std::string> unlisted;           // delivered but not listed (on the next free delivery slots)
  /// Boxes standing on table tops in the cameras' way (no contact): position in the top's frame.
  struct Obstacle {
    std::string table;
    double x_m = 0, y_m = 0, yaw_rad = 0;
    double depth_m = 0, width_m = 0, height_m = 0;
  };
  std::vector<Obstacle> obstacles;
  double weighing_noise_kg = 0.002;    // standard deviation of the wrist scale
  double camera_blur_px = 0;           // Gaussian blur of the head camera's image (sigma, pixels)
  double camera_noise = 0;             // its additive Gaussian noise (sigma, grey levels of 255)
  perception::OdometryDrift odometry;  // how the bases' odometry errs (default: not at all)
  bool localization = true;            // the bases localize by the tables' landmarks
  unsigned seed = 1;                   // of the noise: runs are reproducible
};
/// Reads a scenario file: {true_mass_kg: {tag: kg}, missing: [tag], unlisted: [tag], obstacles:
/// [{table, x, y, yaw, size: [depth, width, height]}], weighing_noise_kg, camera_blur_px,
/// camera_noise, odometry: {scale_error, turn_scale_error, heading_drift_rad_per_m,
/// noise_m_per_sqrt_m, noise_rad_per_sqrt_m}, localization: bool, seed}. An empty path: the
/// default scenario (the world as listed).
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
  double accuracy = 1e-3;  // the integrator's relative accuracy
  std::string run_dir;     // where trajectory.csv, log.txt and frames/ go ("" : nowhere)
  bool maps = true;        // a top-down map PNG after each action
  bool frames = true;      // the head camera's frame at each look, annotated (PNG)
  double video_fps = 2;    // frames/camera.avi: the first robot's head camera, frames per simulated second (0: none)
  std::function<void(const std::string&)> progress;  // one line per action
};

/// What the robot saw when it looked over a table before planning.
struct Sighting {
  std::string tag, table;  // table: the top it stands on ("" if none)
  int slot = -1;           // the table's slot nearest to it
  double x_m = 0, y_m = 0, z_m = 0, yaw_rad = 0;
  bool listed = false;
  double error_m = 0;  // seen against true position (the simulation's, for the log only)
};
struct Survey {
  std::string robot, table, waypoint;
  int views = 0;
  std::vector<Sighting> seen;
  std::vector<std::string> not_seen;  // listed products the robot looked for and did not see
  std::vector<std::string> facts;     // told to the knowledge base
  std::vector<std::string> frames;    // PNG files written
  double seconds = 0;                 // simulated time it took
};

/// One executed action.
struct ActionRecord {
  std::string robot, text;  // "(pick robot1 cube_8 stock_table wp_table_1)"
  std::string action;
  std::vector<std::string> args;
  double planned_start_s = 0, planned_duration_s = 0;
  double start_s = 0, end_s = 0;
  std::string outcome;  // "ok" or what went wrong
  // A pick: how far the product's perceived position was from its true one (-1: not seen).
  double perception_error_m = -1;
  std::vector<std::string> changed_facts;
};

struct ProductFinal {
  std::string tag, place;  // a table, "floor", "held", "stock" (never moved: not in the scene) or "unknown"
  double x_m = 0, y_m = 0, z_m = 0;
  bool resting = false;
  double slot_error_m = -1;  // placed by the robot: its centre's distance from its slot's (-1: not placed)
};

struct ExecutionResult {
  bool completed = false;  // every goal reached
  std::string stop_reason;
  std::vector<ActionRecord> actions;
  std::vector<std::string> log;  // log.txt's lines
  std::vector<ProductFinal> products;
  std::vector<planner::Plan> plans;  // the first plan and each replan (times in simulation time)
  std::optional<Survey> survey;      // the look before planning, when there was one
  int replans = 0;
  double sim_seconds = 0, wall_seconds = 0;
  double max_tcp_error_m = 0;  // the largest distance of the tool from its target at a grasp or release
  // Localization: how many times a base localized, and the largest error of the base's belief
  // (distance of the pose it believed from its true pose) before and after.
  int localizations = 0;
  double max_belief_error_before_m = 0, max_belief_error_after_m = 0;
};

/// The integrators ExecuteOptions::integrator may name.
std::vector<std::string> integrator_names();

class Executor;

/// A simulation of the store's world, the robots' controllers and their eyes. The knowledge base
/// learns of the world only through what the robot senses.
class Simulation {
 public:
  /// Builds the scene: the delivered products on the delivery table (as the scenario has them),
  /// every robot at its start. Errors that prevent a simulation (a robot or camera file that
  /// does not load, a table out of reach, deliveries that do not fit) are in diag: nullptr.
  static std::unique_ptr<Simulation> open(knowledge::Store& store, const Scenario& scenario,
                                          const ExecuteOptions& options, reasoner::Diagnostics& diag);
  ~Simulation();

  /// The first robot looks over the delivery table (driving to its waypoint first when it stands
  /// elsewhere; looking around when a listed product is not in the first view) and tells the
  /// knowledge base what it saw (seen/7, surveyed/1). Plan after it.
  std::optional<Survey> survey(reasoner::Diagnostics& diag);

  /// One view of the first robot's head camera, the robot put at `waypoint` (the knowledge base
  /// is not told) with its head aimed at the centre of `table`'s top: the frame with its
  /// detections drawn is written to `png`; what it saw is returned (nullopt: an unknown name, in
  /// diag, or the file could not be written). For authoring worlds: `restock look`.
  std::optional<std::vector<Sighting>> snapshot(const std::string& waypoint, const std::string& table,
                                                const std::string& png, reasoner::Diagnostics& diag);

  /// Runs `plan` (for the store's current goals), from the simulation's present time.
  std::optional<ExecutionResult> run(const planner::Plan& plan, reasoner::Diagnostics& diag);

 private:
  Simulation() = default;
  std::unique_ptr<Executor> impl_;
};

}  // namespace restock::simulator::dispatch