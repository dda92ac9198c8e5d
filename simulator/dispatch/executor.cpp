#include "simulator/dispatch/executor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "planner/kb_problem.h"
#include "planner/pddl/parser.h"
#include "planner/solve.h"
#include "planner/store_bound.h"
#include "simulator/control/controllers.h"
#include "simulator/dispatch/eyes.h"
#include "simulator/model/kinematics.h"
#include "simulator/perception/landmarks.h"
#include "simulator/perception/localization.h"
#include "simulator/report/map.h"
#include "simulator/report/video.h"
#include "simulator/world/scene.h"

namespace restock::simulator::dispatch {

namespace fs = std::filesystem;
using SimTK::Rotation;
using SimTK::State;
using SimTK::Transform;
using SimTK::Vec3;

std::optional<Scenario> load_scenario(const std::string& path, reasoner::Diagnostics& diag) {
  if (path.empty()) return Scenario{};
  auto file = std::make_shared<const std::string>(path);
  auto at = [&](const YAML::Node& n) {
    YAML::Mark m = n.Mark();
    return reasoner::SourceLocation{file, static_cast<std::uint32_t>(m.line + 1),
                                    static_cast<std::uint32_t>(m.column + 1)};
  };
  Scenario s;
  s.file = path;
  YAML::Node doc;
  try {
    doc = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    diag.error({file, 0, 0}, "cannot read the scenario file");
    return std::nullopt;
  } catch (const YAML::ParserException& e) {
    diag.error({file, static_cast<std::uint32_t>(e.mark.line + 1), static_cast<std::uint32_t>(e.mark.column + 1)},
               "YAML syntax error: " + e.msg);
    return std::nullopt;
  }
  if (doc.IsNull()) return s;
  if (!doc.IsMap()) {
    diag.error(at(doc),
               "a scenario is a map {true_mass_kg, missing, unlisted, weighing_noise_kg, camera_blur_px, "
               "camera_noise, seed}");
    return std::nullopt;
  }
  bool ok = true;
  auto number = [&](const YAML::Node& n, const std::string& what, double& out) {
    try {
      out = n.as<double>();
      if (std::isfinite(out) && out >= 0) return true;
    } catch (const YAML::Exception&) {
    }
    diag.error(at(n), what + " must be a non-negative number");
    ok = false;
    return false;
  };
  auto real_number = [&](const YAML::Node& n, const std::string& what, double& out) {
    try {
      out = n.as<double>();
      if (std::isfinite(out)) return true;
    } catch (const YAML::Exception&) {
    }
    diag.error(at(n), what + " must be a number");
    ok = false;
    return false;
  };
  for (const auto& kv : doc) {
    std::string key = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    if (key == "true_mass_kg") {
      if (!v.IsMap()) {
        diag.error(at(v), "'true_mass_kg' must map product tags to kilograms");
        ok = false;
        continue;
      }
      for (const auto& m : v) {
        double kg = 0;
        if (number(m.second, "the true mass of '" + m.first.as<std::string>() + "'", kg)) {
          if (kg <= 0) {
            diag.error(at(m.second), "the true mass of '" + m.first.as<std::string>() + "' must be positive");
            ok = false;
          }
          s.true_mass_kg[m.first.as<std::string>()] = kg;
        }
      }
    } else if (key == "missing") {
      if (!v.IsSequence()) {
        diag.error(at(v), "'missing' must be a list of product tags");
        ok = false;
        continue;
      }
      for (const auto& tag : v) s.missing.insert(tag.as<std::string>());
    } else if (key == "unlisted") {
      if (!v.IsSequence()) {
        diag.error(at(v), "'unlisted' must be a list of product tags");
        ok = false;
        continue;
      }
      for (const auto& tag : v) s.unlisted.push_back(tag.as<std::string>());
    } else if (key == "obstacles") {
      if (!v.IsSequence()) {
        diag.error(at(v), "'obstacles' must be a list of {table, x, y, yaw, size: [depth, width, height]}");
        ok = false;
        continue;
      }
      for (const auto& o : v) {
        Scenario::Obstacle box;
        bool good = o.IsMap() && o["table"] && o["size"] && o["size"].IsSequence() && o["size"].size() == 3;
        if (good) {
          box.table = o["table"].as<std::string>();
          for (const auto& kv : o) {
            const std::string k = kv.first.as<std::string>();
            if (k == "x")
              good = real_number(kv.second, "an obstacle's 'x'", box.x_m) && good;
            else if (k == "y")
              good = real_number(kv.second, "an obstacle's 'y'", box.y_m) && good;
            else if (k == "yaw")
              good = real_number(kv.second, "an obstacle's 'yaw'", box.yaw_rad) && good;
            else if (k != "table" && k != "size") {
              diag.error(at(kv.first), "unknown key '" + k + "' of an obstacle (expected table, x, y, yaw, size)");
              good = ok = false;
            }
          }
          double* size[3] = {&box.depth_m, &box.width_m, &box.height_m};
          for (std::size_t i = 0; i < 3; ++i) good = number(o["size"][i], "an obstacle's size", *size[i]) && good;
        } else {
          diag.error(at(o), "an obstacle is {table, x, y, yaw, size: [depth, width, height]} (metres, radians)");
          ok = false;
        }
        if (good) s.obstacles.push_back(box);
      }
    } else if (key == "odometry") {
      if (!v.IsMap()) {
        diag.error(at(v),
                   "'odometry' must be a map {scale_error, turn_scale_error, heading_drift_rad_per_m, "
                   "noise_m_per_sqrt_m, noise_rad_per_sqrt_m}");
        ok = false;
        continue;
      }
      auto& d = s.odometry;
      const std::map<std::string, double*> fields = {{"scale_error", &d.scale_error},
                                                     {"turn_scale_error", &d.turn_scale_error},
                                                     {"heading_drift_rad_per_m", &d.heading_drift_rad_per_m},
                                                     {"noise_m_per_sqrt_m", &d.noise_m_per_sqrt_m},
                                                     {"noise_rad_per_sqrt_m", &d.noise_rad_per_sqrt_m}};
      for (const auto& f : v) {
        const std::string k = f.first.as<std::string>();
        auto it = fields.find(k);
        if (it == fields.end()) {
          diag.error(at(f.first), "unknown key '" + k +
                                      "' of 'odometry' (expected scale_error, turn_scale_error, "
                                      "heading_drift_rad_per_m, noise_m_per_sqrt_m, noise_rad_per_sqrt_m)");
          ok = false;
          continue;
        }
        real_number(f.second, "'" + k + "' of 'odometry'", *it->second);
      }
    } else if (key == "localization") {
      try {
        s.localization = v.as<bool>();
      } catch (const YAML::Exception&) {
        diag.error(at(v), "'localization' must be true or false");
        ok = false;
      }
    } else if (key == "weighing_noise_kg") {
      number(v, "'weighing_noise_kg'", s.weighing_noise_kg);
    } else if (key == "camera_blur_px") {
      number(v, "'camera_blur_px'", s.camera_blur_px);
    } else if (key == "camera_noise") {
      number(v, "'camera_noise'", s.camera_noise);
    } else if (key == "seed") {
      double seed = 0;
      if (number(v, "'seed'", seed)) s.seed = static_cast<unsigned>(seed);
    } else {
      diag.error(at(kv.first), "unknown key '" + key +
                                   "' in the scenario (expected true_mass_kg, missing, unlisted, obstacles, "
                                   "weighing_noise_kg, camera_blur_px, camera_noise, odometry, localization, "
                                   "seed)");
      ok = false;
    }
  }
  if (!ok) return std::nullopt;
  s.odometry.seed = s.seed;
  return s;
}

namespace {

std::string real(double v) { return fmt::format("{:.6g}", v); }

// A look: the head turns in this time (its joints are fast; the camera is light), then the frame
// is taken. A pick's look is its first part, within the approach's time.
constexpr double kLookSeconds = 0.5;
// Looking around a table: a step of the base to each side, along the table's width (half a metre:
// enough to see past a board standing in front of a product; less is not).
constexpr double kStepAsideM = 0.5;
// A localization this uncertain (standard deviations of position and yaw) does not replace the
// odometry: two landmarks in view give some 4 mm and 0.23 degrees, one gives ten times that.
constexpr double kLocalizeSigmaM = 0.01, kLocalizeSigmaRad = 0.01;
// After localizing, a base further than this from its waypoint's pose drives there.
constexpr double kLocalizeToleranceM = 0.003, kLocalizeToleranceRad = 0.005;
// A pick looks this many times, half a second apart (8 s: longer than another robot's pick at the
// same table, whose arm may be in the way), before it reports its product missing.
constexpr int kPickLooks = 16;

std::string dl_symbol(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

/// A planar pose as a transform (about the vertical, on the floor).
Transform planar3(const control::PlanarPose& p) {
  return Transform(Rotation(p.yaw_rad, SimTK::ZAxis), Vec3(p.x_m, p.y_m, 0));
}

/// The heading of a frame's x axis about the vertical (rad).
double yaw_of(const Rotation& rotation) {
  Vec3 x_axis = rotation.x();
  return std::atan2(x_axis[1], x_axis[0]);
}

/// Of the four headings `base` + k quarter turns (a cube's faces), the one nearest `current`.
double nearest_quarter_turn(double base, double current) {
  double best = base, best_gap = 10;
  for (int k = 0; k < 4; ++k) {
    double yaw = base + k * SimTK::Pi / 2;
    double gap = std::abs(std::remainder(yaw - current, 2 * SimTK::Pi));
    if (gap < best_gap) best = yaw, best_gap = gap;
  }
  return best;
}

}  // namespace

/// One phase of an arm action: the joint targets it moves to and when it ends.
struct Phase {
  std::string name;
  double end_s = 0;
  std::vector<double> arm_q;  // target of the arm joints (empty: hold)
  double finger_q = -1;       // target opening of each finger (negative: hold)
};

/// What a robot is doing now.
struct Activity {
  bool busy = false;
  planner::PlanStep step;
  std::deque<Phase> phases;
  std::string product, table;
  int slot = -1;
  std::vector<double> weigh_samples;
  SimTK::Vec3 believed{0};                      // a pick: where the knowledge base has the product
  int looks = 0;                                // a pick: looks that did not find it
  std::optional<SimTK::Transform> seen_before;  // a pick: the product's pose when the robot looked over its table
  ActionRecord record;
};

class Executor {
 public:
  Executor(knowledge::Store& store, const Scenario& scenario, const ExecuteOptions& options,
           reasoner::Diagnostics& diag)
      : store_(store),
        engine_(store.engine()),
        scenario_(scenario),
        options_(options),
        diag_(&diag),
        rng_(scenario.seed) {}

  bool set_up();
  std::optional<Survey> survey();
  std::optional<std::vector<Sighting>> snapshot(const std::string& waypoint, const std::string& table,
                                                const std::string& png);
  std::optional<ExecutionResult> run(const planner::Plan& plan);
  void set_diagnostics(reasoner::Diagnostics& diag) { diag_ = &diag; }
  const std::string& integrator_name() const { return options_.integrator; }

 private:
  // Knowledge base access.
  bool holds(const std::string& query);
  std::vector<std::vector<std::string>> answers(const std::string& query);
  void tell(const std::string& relation, const std::vector<std::string>& fields, bool assert_it,
            std::vector<std::string>& changes);
  void evaluate();
  std::string goal_table(const std::string& product);
  /// The world's duration of one phase of the arm's pick or place.
  double phase_seconds(const std::string& action, const std::string& phase) const;
  /// A pick's first look: part of its approach's time.
  double pick_look_seconds() const { return std::min(kLookSeconds, phase_seconds("pick", "approach") / 2); }

  // Simulation.
  void step_to(double t);
  void reinitialize();
  void sleep_resting_products();
  SimTK::Transform pose_ground_tcp(std::size_t robot, const State& state) const;
  std::optional<std::vector<double>> solve_arm(std::size_t robot, const Transform& target,
                                               const std::vector<double>& seed, double* error_m = nullptr);
  std::vector<double> arm_q(std::size_t robot) const;
  void start_joint_moves(std::size_t robot, const std::vector<double>& q, double finger_q, double duration_s);
  Transform slot_pose(const knowledge::Table& table, int slot);
  Transform grasp_orientation_pose(std::size_t robot, const Vec3& p, double product_yaw) const;
  bool check_reach();

  // Looking.
  /// Turns `robot`'s head to aim at `target` over `seconds` of simulation, then looks.
  View look_at(std::size_t robot, const Vec3& target, double seconds);
  void point_head(std::size_t robot, const perception::HeadAim& aim, double seconds);
  /// Runs the simulation for `seconds` with no action starting (the robots' targets as they are).
  void wait(double seconds);
  /// Whether a point is a product's centre standing on a table's top.
  bool on_top(const knowledge::Table& table, const Vec3& p) const;
  /// A product seen, as the knowledge base is told it: the table it stands on and its nearest slot
  /// (and, for the log, how far it is from where the simulation has it).
  Sighting sighting(std::size_t robot, const Seen& seen);
  /// Drives `robot`'s base from where it stands to `to` (simulated; the knowledge base is not told).
  void drive(std::size_t robot, const control::PlanarPose& to);
  /// Starts the base towards `to` (where the robot believes it is going: its odometry takes it
  /// somewhere near); the move's duration.
  double command_drive(std::size_t robot, const control::PlanarPose& to);
  /// Maps a point the robot believes to be somewhere in the store's frame to where it truly is
  /// relative to the robot: what its arm and head reach when they aim at it.
  Transform belief_to_truth(std::size_t robot) const;
  /// At a table: the robot looks at the table's landmarks, solves its pose graph and corrects
  /// its belief; the move that brings its base to `target` then, if it is off (0: none needed).
  double localize(std::size_t robot, const std::string& table, const control::PlanarPose& target);
  control::PlanarPose base_pose(std::size_t robot) const;
  /// Puts a robot's base at a waypoint in `state` (a copy for asking, not the simulation's) and
  /// realizes it to Position.
  void place_base(State& state, const world::SceneRobot& robot, const knowledge::Waypoint& wp) const;
  /// Writes a view's annotated frame to frames/ (when frames are on); the file's name.
  std::string save_frame(const View& view, const std::string& caption);
  /// Ends a pick's look: finds the product in view (looking around if need be), then plans the
  /// arm's motion to the pose seen; false when the pick cannot go on (finished with the reason).
  bool plan_pick(std::size_t robot);

  // Dispatch.
  void load_plan(const planner::Plan& plan, double offset_s);
  bool start_action(std::size_t robot, const planner::PlanStep& step, double planned_start);
  void advance(std::size_t robot);
  void finish(std::size_t robot, const std::string& outcome);
  void replan_needed(const std::string& reason);
  bool replan();
  void record_trajectory();
  /// The first robot's head camera into camera.avi when a frame is due (and `frame`, when given,
  /// as the next frame: a look's annotated view).
  void record_video(const cv::Mat* frame = nullptr);
  void write_map(const std::string& caption);
  void log(const std::string& line);
  std::size_t robot_index(const std::string& name) const;

  knowledge::Store& store_;
  reasoner::Engine& engine_;
  const Scenario scenario_;  // a copy: the simulation outlives the caller's scenario
  ExecuteOptions options_;
  reasoner::Diagnostics* diag_;
  std::mt19937 rng_;
  std::unique_ptr<Eyes> eyes_;
  int frame_count_ = 0;
  std::unique_ptr<report::VideoWriter> video_;
  std::vector<perception::Odometry> odometry_;
  std::vector<perception::Localizer> localizers_;
  std::vector<double> travelled_at_node_;
  std::set<std::string> mishandled_;  // a grasp that missed it, or a release where it did not rest
  double next_video_s_ = 0;

  std::vector<world::ProductSpec> specs_;
  std::unique_ptr<world::Scene> scene_;
  std::unique_ptr<control::Controllers> controllers_;
  std::unique_ptr<SimTK::Integrator> integrator_;
  std::vector<std::deque<std::pair<planner::PlanStep, double>>> queues_;  // per robot: step, planned start
  std::vector<Activity> activities_;
  std::vector<std::string> waiting_on_;  // per robot: the knowledge-base condition its next step waits for
  std::map<std::string, double> listed_mass_;
  std::map<std::string, double> quiet_s_;  // how long each product has been still
  std::set<std::pair<std::string, int>> reserved_;
  std::string replan_reason_;
  ExecutionResult result_;
  std::ofstream trajectory_;
  double next_trajectory_s_ = 0;
  double last_sleep_check_s_ = 0;
  int map_count_ = 0;
};

bool Executor::holds(const std::string& query) {
  auto r = engine_.query(query);
  if (!r) {
    engine_.diagnostics().clear();
    return false;
  }
  return !r->rows.empty();
}

std::vector<std::vector<std::string>> Executor::answers(const std::string& query) {
  std::vector<std::vector<std::string>> out;
  auto r = engine_.query(query);
  if (!r) {
    engine_.diagnostics().clear();
    return out;
  }
  for (const auto& row : r->rows) {
    std::vector<std::string> line;
    for (std::size_t i = 0; i < row.size(); ++i) line.push_back(engine_.format_value(row[i], r->types[i]));
    out.push_back(line);
  }
  return out;
}

void Executor::tell(const std::string& relation, const std::vector<std::string>& fields, bool assert_it,
                    std::vector<std::string>& changes) {
  std::string atom = relation + "(";
  for (std::size_t i = 0; i < fields.size(); ++i) atom += (i ? ", " : "") + fields[i];
  atom += ")";
  std::vector<std::string> plain;
  for (const auto& f : fields) {
    if (f.size() < 2 || f.front() != '"') {
      plain.push_back(f);
      continue;
    }
    std::string text;  // the symbol dl_symbol quoted
    for (std::size_t i = 1; i + 1 < f.size(); ++i) text += f[i] == '\\' && i + 2 < f.size() ? f[++i] : f[i];
    plain.push_back(text);
  }
  bool ok = assert_it ? engine_.add_fact(relation, plain, "simulation") : engine_.retract_fact(relation, plain);
  engine_.diagnostics().clear();
  if (ok) changes.push_back((assert_it ? "+" : "-") + atom);
}

void Executor::evaluate() {
  if (!engine_.evaluate()) {
    log("knowledge base: evaluation failed: " + engine_.diagnostics().format_all(false));
    engine_.diagnostics().clear();
  }
}

std::string Executor::goal_table(const std::string& product) {
  auto rows = answers("goal_on(" + dl_symbol(product) + ", T)");
  return rows.empty() ? "" : rows[0][0];
}

double Executor::phase_seconds(const std::string& action, const std::string& phase) const {
  for (const auto& p : store_.world().geometry.arm_phases)
    if (p.action == action && p.phase == phase) return p.seconds;
  return 0.0;
}

std::size_t Executor::robot_index(const std::string& name) const {
  for (std::size_t i = 0; i < scene_->robots().size(); ++i)
    if (scene_->robots()[i].name == name) return i;
  return scene_->robots().size();
}

void Executor::log(const std::string& line) {
  double t = integrator_ ? integrator_->getTime() : 0.0;
  result_.log.push_back(fmt::format("{:9.3f}  {}", t, line));
}

Transform Executor::slot_pose(const knowledge::Table& table, int slot) {
  auto rows = answers("slot(" + dl_symbol(table.name) + ", " + std::to_string(slot) + ", X, Y)");
  double x = rows.empty() ? 0 : std::stod(rows[0][0]), y = rows.empty() ? 0 : std::stod(rows[0][1]);
  Transform top = world::Scene::pose_ground_table_top(table);
  return top * Transform(Vec3(x, y, store_.world().geometry.product_size_m / 2));
}

bool Executor::set_up() {
  const auto& world = store_.world();
  for (const auto& p : store_.products()) listed_mass_[p.tag] = p.weight_kg;
  // Products where the knowledge base says they stand, with their true masses.
  auto on = answers("now_on(P, T, S)");
  for (const auto& row : on) {
    const knowledge::Table* table = world.table(row[1]);
    int slot = std::stoi(row[2]);
    if (holds("delivery_overflow(" + dl_symbol(row[0]) + ")")) {
      auto cap = answers("table_capacity(" + dl_symbol(row[1]) + ", N)");
      diag_->error({}, fmt::format("{} products were delivered, but the delivery table '{}' has {} slots: make it "
                                   "larger in the world description",
                                   on.size(), row[1], cap.empty() ? "0" : cap[0][0]));
      return false;
    }
    if (scenario_.missing.count(row[0])) continue;
    world::ProductSpec spec;
    spec.tag = row[0];
    spec.mass_kg = scenario_.true_mass_kg.count(row[0]) ? scenario_.true_mass_kg.at(row[0]) : listed_mass_[row[0]];
    if (!(spec.mass_kg > 0)) spec.mass_kg = 0.05;  // an empty package still has its box
    spec.pose_ground_product = slot_pose(*table, slot);
    specs_.push_back(spec);
  }
  // Deliveries nobody listed stand on the delivery table's next slots.
  if (!scenario_.unlisted.empty()) {
    const knowledge::Table* table = world.table(world.delivery_table);
    int capacity = 0;
    for (const auto& row : answers("table_capacity(" + dl_symbol(table->name) + ", N)")) capacity = std::stoi(row[0]);
    int slot = static_cast<int>(on.size());
    for (const auto& tag : scenario_.unlisted) {
      if (listed_mass_.count(tag)) {
        diag_->error({}, "scenario: 'unlisted' product '" + tag + "' is in the product list");
        return false;
      }
      if (slot >= capacity) {
        diag_->error({}, fmt::format("scenario: no slot left on '{}' for unlisted product '{}' ({} slots)", table->name,
                                     tag, capacity));
        return false;
      }
      specs_.push_back(world::ProductSpec{tag, 0.5, slot_pose(*table, slot++)});
    }
  }
  for (const auto& [tag, kg] : scenario_.true_mass_kg)
    if (!listed_mass_.count(tag)) diag_->warning({}, "scenario: product '" + tag + "' is not in the product list");
  scene_ = world::Scene::build(world, specs_, *diag_);
  if (!scene_) return false;
  for (const auto& o : scenario_.obstacles) {
    const knowledge::Table* table = world.table(o.table);
    if (!table) {
      diag_->error({}, "scenario: an obstacle stands on unknown table '" + o.table + "'");
      return false;
    }
    scene_->obstacles().push_back(
        world::Obstacle{o.table,
                        world::Scene::pose_ground_table_top(*table) *
                            Transform(Rotation(o.yaw_rad, SimTK::ZAxis), Vec3(o.x_m, o.y_m, o.height_m / 2)),
                        Vec3(o.depth_m, o.width_m, o.height_m)});
  }
  controllers_ = std::make_unique<control::Controllers>(*scene_);
  std::vector<std::string> tags;
  for (const auto& spec : specs_) tags.push_back(spec.tag);
  for (const auto& p : store_.products())
    if (!scenario_.missing.count(p.tag)) tags.push_back(p.tag);
  std::sort(tags.begin(), tags.end());
  tags.erase(std::unique(tags.begin(), tags.end()), tags.end());
  auto tag_map = product_tags(world, tags, *diag_);
  if (!tag_map) return false;
  eyes_ = Eyes::create(world, *tag_map, scenario_.camera_blur_px, scenario_.camera_noise, scenario_.seed, *diag_);
  if (!eyes_) return false;
  State state = scene_->initial_state(specs_);
  for (const auto& robot : scene_->robots()) {
    // Stowed: the arm out of the head camera's view.
    const std::vector<double> stow = model::arm_stow_q();
    for (std::size_t i = 0; i < robot.arm_joints.size() && i < stow.size(); ++i)
      model::set_joint_q(scene_->matter, state, robot.model.joints[robot.arm_joints[i]], stow[i]);
    for (int f : {robot.finger_left, robot.finger_right})
      model::set_joint_q(scene_->matter, state, robot.model.joints[f], 0.04);
  }
  scene_->system.realize(state, SimTK::Stage::Position);
  controllers_->tune(state);
  for (std::size_t r = 0; r < scene_->robots().size(); ++r) {
    const auto& robot = scene_->robots()[r];
    auto& targets = controllers_->targets(r);
    for (std::size_t j = 0; j < robot.model.joints.size(); ++j) {
      const auto& joint = robot.model.joints[j];
      if (joint.nq != 1) continue;
      double q = model::joint_q(scene_->matter, state, joint);
      targets.joints[j] = control::JointMove{q, q, 0, 0};
    }
  }
  const std::string& name = options_.integrator;
  SimTK::MultibodySystem& sys = scene_->system;
  if (name == "rk-merson")
    integrator_ = std::make_unique<SimTK::RungeKuttaMersonIntegrator>(sys);
  else if (name == "rk3")
    integrator_ = std::make_unique<SimTK::RungeKutta3Integrator>(sys);
  else if (name == "rk-feldberg")
    integrator_ = std::make_unique<SimTK::RungeKuttaFeldbergIntegrator>(sys);
  else if (name == "verlet")
    integrator_ = std::make_unique<SimTK::VerletIntegrator>(sys);
  else if (name == "semi-explicit-euler2")
    integrator_ = std::make_unique<SimTK::SemiExplicitEuler2Integrator>(sys);
  else if (name == "cpodes")
    integrator_ = std::make_unique<SimTK::CPodesIntegrator>(sys);
  else {
    std::string list;
    for (const auto& n : integrator_names()) list += (list.empty() ? "" : ", ") + n;
    diag_->error({}, "unknown integrator '" + name + "' (expected " + list + ")");
    return false;
  }
  integrator_->setAccuracy(options_.accuracy);
  // Steps end exactly at the control ticks: no interpolated states to build (a State copy is
  // the largest cost of a step in a scene with many products).
  integrator_->setAllowInterpolation(false);
  integrator_->setMaximumStepSize(0.02);  // no contact is stepped over
  integrator_->initialize(state);
  activities_.resize(scene_->robots().size());
  waiting_on_.resize(scene_->robots().size());
  queues_.resize(scene_->robots().size());
  // Each base's odometry from its start (it knows where it starts), and its pose graph.
  const auto landmarks = perception::table_landmarks(world);
  for (std::size_t r = 0; r < scene_->robots().size(); ++r) {
    const Vec3 start = scene_->robots()[r].pose_start;
    perception::OdometryDrift drift = scenario_.odometry;
    drift.seed += r;
    odometry_.emplace_back(control::PlanarPose{start[0], start[1], start[2]}, drift);
    perception::LocalizerOptions lo;
    lo.focal_px = eyes_->camera().K(0, 0);
    localizers_.emplace_back(landmarks, lo);
    travelled_at_node_.push_back(0);
  }
  if (!check_reach()) return false;
  if (!options_.run_dir.empty()) {
    trajectory_.open(fs::path(options_.run_dir) / "trajectory.csv");
    std::string header = "time_s";
    for (const auto& robot : scene_->robots()) {
      header += fmt::format("\t{0}_x\t{0}_y\t{0}_yaw", robot.name);
      for (int j : robot.arm_joints) header += "\t" + robot.name + "_" + robot.model.joints[j].name;
      header += "\t" + robot.name + "_fingers";
    }
    for (const auto& p : scene_->products()) header += fmt::format("\t{0}_x\t{0}_y\t{0}_z\t{0}_yaw", p.tag);
    trajectory_ << header << "\n";
    if (options_.maps || options_.frames || options_.video_fps > 0)
      fs::create_directories(fs::path(options_.run_dir) / "frames");
    if (options_.video_fps > 0) {
      std::string why;
      const auto& camera = eyes_->camera();
      video_ = report::VideoWriter::open((fs::path(options_.run_dir) / "frames" / "camera.avi").string(),
                                         options_.video_fps, camera.width, camera.height, why);
      if (!video_) diag_->warning({}, "no camera.avi: " + why);
    }
  }
  return true;
}

std::vector<double> Executor::arm_q(std::size_t robot) const {
  const auto& r = scene_->robots()[robot];
  std::vector<double> q;
  for (int j : r.arm_joints) q.push_back(model::joint_q(scene_->matter, integrator_->getState(), r.model.joints[j]));
  return q;
}

Transform Executor::pose_ground_tcp(std::size_t robot, const State& state) const {
  return model::pose_ground_link(scene_->matter, state, *scene_->robots()[robot].tcp);
}

std::optional<std::vector<double>> Executor::solve_arm(std::size_t robot, const Transform& target,
                                                       const std::vector<double>& seed, double* error_m) {
  const auto& r = scene_->robots()[robot];
  State state = integrator_->getState();
  for (std::size_t i = 0; i < r.arm_joints.size() && i < seed.size(); ++i)
    model::set_joint_q(scene_->matter, state, r.model.joints[r.arm_joints[i]], seed[i]);
  // The base is where its path ends (IK for a table is asked while the robot stands at it).
  scene_->system.realize(state, SimTK::Stage::Position);
  model::IkResult ik = model::solve_ik(scene_->matter, state, r.model, *r.tcp, r.arm_joints, target);
  if (error_m) *error_m = ik.position_error_m;
  if (!ik.converged) return std::nullopt;
  return ik.q;
}

Transform Executor::grasp_orientation_pose(std::size_t robot, const Vec3& p, double product_yaw) const {
  // Top-down: the tool's z points down; of the four yaws that align the fingers with the cube's
  // faces, the one nearest the tool's own (the arm turns least).
  double current = yaw_of(pose_ground_tcp(robot, integrator_->getState()).R());
  Rotation down =
      Rotation(nearest_quarter_turn(product_yaw, current), SimTK::ZAxis) * Rotation(SimTK::Pi, SimTK::XAxis);
  return Transform(down, p);
}

bool Executor::check_reach() {
  // From each table's waypoint, the arm must reach every slot of its top from above.
  const auto& world = store_.world();
  bool ok = true;
  // Every robot of a world is built from the same robot file: the first one stands for all.
  for (std::size_t r = 0; r < std::min<std::size_t>(scene_->robots().size(), 1); ++r) {
    for (const auto& table : world.tables) {
      const knowledge::Waypoint* wp = world.waypoint(table.waypoint);
      State state = integrator_->getState();
      const auto& robot = scene_->robots()[r];
      place_base(state, robot, *wp);  // the base as it stands at the table's waypoint
      double farthest = 0;
      Transform worst;
      for (const auto& row : answers("slot(" + dl_symbol(table.name) + ", S, X, Y)")) {
        Transform p = slot_pose(table, std::stoi(row[0]));
        double d = std::hypot(p.p()[0] - wp->x_m, p.p()[1] - wp->y_m);
        if (d > farthest) farthest = d, worst = p;
      }
      if (farthest > 0) {
        Rotation down = Rotation(table.yaw_rad + SimTK::Pi, SimTK::ZAxis) * Rotation(SimTK::Pi, SimTK::XAxis);
        model::IkResult ik = model::solve_ik(scene_->matter, state, robot.model, *robot.tcp, robot.arm_joints,
                                             Transform(down, worst.p()));
        model::IkResult high = model::solve_ik(scene_->matter, state, robot.model, *robot.tcp, robot.arm_joints,
                                               Transform(down, worst.p() + Vec3(0, 0, 0.2)));
        if (!ik.converged || !high.converged) {
          // How far the arm does reach in that direction, for the message.
          Vec3 dir = (worst.p() - Vec3(wp->x_m, wp->y_m, worst.p()[2])) / farthest;
          double lo = 0.2, hi = farthest;
          for (int i = 0; i < 12; ++i) {
            double mid = (lo + hi) / 2;
            Vec3 p = Vec3(wp->x_m, wp->y_m, worst.p()[2]) + mid * dir;
            (model::solve_ik(scene_->matter, state, robot.model, *robot.tcp, robot.arm_joints, Transform(down, p))
                     .converged
                 ? lo
                 : hi) = mid;
          }
          diag_->error({}, fmt::format("table '{}': its farthest slot is {:.2f} m from waypoint '{}', beyond the "
                                       "arm's reach of {:.2f} m at the table's height ({:.2f} m)",
                                       table.name, farthest, table.waypoint, lo, table.height_m));
          ok = false;
        }
      }
    }
  }
  return ok;
}

void Executor::reinitialize() {
  integrator_->updAdvancedState().invalidateAllCacheAtOrAbove(SimTK::Stage::Instance);
  integrator_->reinitialize(SimTK::Stage::Instance, false);
  // Readers between steps (sensing, maps, the trajectory) see a realized state.
  scene_->system.realize(integrator_->getState(), SimTK::Stage::Velocity);
}

void Executor::step_to(double t) {
  while (integrator_->getTime() < t - 1e-12) {
    integrator_->stepTo(t);
  }
  // RESTOCK_SIM_TRACE=PERIOD: the integrator's statistics every PERIOD simulated seconds (5 if none).
  static const char* trace_env = std::getenv("RESTOCK_SIM_TRACE");
  static const bool trace = trace_env != nullptr;
  static const double trace_every = trace && std::atof(trace_env) > 0 ? std::atof(trace_env) : 5.0;
  if (trace && std::fmod(t, trace_every) < options_.control_period_s - 1e-9)
    std::fprintf(stderr, "sim %.2f s: %d steps, %d attempts, last step %.2e s\n", t, integrator_->getNumStepsTaken(),
                 integrator_->getNumStepsAttempted(), integrator_->getPreviousStepSizeTaken());
}

void Executor::sleep_resting_products() {
  // Products at rest are locked (as game engines put bodies to sleep) until a gripper takes them.
  const State& state = integrator_->getState();
  if (state.getTime() < last_sleep_check_s_ + 0.05 - 1e-9) return;  // 20 checks a second are enough
  std::set<SimTK::MobilizedBodyIndex> held;
  for (std::size_t r = 0; r < activities_.size(); ++r)
    if (controllers_->targets(r).holding) held.insert(controllers_->targets(r).held_body);
  std::vector<SimTK::MobilizedBodyIndex> to_lock;
  for (const auto& p : scene_->products()) {
    const SimTK::MobilizedBody& mobod = scene_->matter.getMobilizedBody(p.body);
    if (mobod.isLocked(state) || held.count(p.body)) {
      quiet_s_[p.tag] = 0;
      continue;
    }
    auto [v, w] = scene_->product_speed(state, p);
    if (v < 2e-3 && w < 2e-2)
      quiet_s_[p.tag] += state.getTime() - last_sleep_check_s_;
    else
      quiet_s_[p.tag] = 0;
    if (quiet_s_[p.tag] >= 0.3) to_lock.push_back(p.body);
  }
  last_sleep_check_s_ = state.getTime();
  if (to_lock.empty()) return;
  State& advanced = integrator_->updAdvancedState();
  for (auto body : to_lock) scene_->matter.getMobilizedBody(body).lock(advanced);
  reinitialize();
}

void Executor::start_joint_moves(std::size_t robot, const std::vector<double>& q, double finger_q, double duration_s) {
  const auto& r = scene_->robots()[robot];
  auto& targets = controllers_->targets(robot);
  double now = integrator_->getTime();
  const State& state = integrator_->getState();
  for (std::size_t i = 0; i < q.size() && i < r.arm_joints.size(); ++i) {
    int j = r.arm_joints[i];
    double from, v;
    targets.joints[j].evaluate(now, from, v);
    targets.joints[j] = control::JointMove{from, q[i], now, duration_s};
  }
  if (finger_q >= 0)
    for (int f : {r.finger_left, r.finger_right}) {
      double from = model::joint_q(scene_->matter, state, r.model.joints[f]);
      targets.joints[f] = control::JointMove{from, finger_q, now, duration_s};
    }
}

control::PlanarPose Executor::base_pose(std::size_t robot) const {
  const auto& r = scene_->robots()[robot];
  const SimTK::MobilizedBody& base = scene_->matter.getMobilizedBody(r.model.joints[r.base_joint].body);
  const State& state = integrator_->getState();
  return control::PlanarPose{base.getOneQ(state, 1), base.getOneQ(state, 2), base.getOneQ(state, 0)};
}

void Executor::place_base(State& state, const world::SceneRobot& robot, const knowledge::Waypoint& wp) const {
  const SimTK::MobilizedBody& base = scene_->matter.getMobilizedBody(robot.model.joints[robot.base_joint].body);
  base.setOneQ(state, 0, wp.yaw_rad);  // planar: yaw, x, y
  base.setOneQ(state, 1, wp.x_m);
  base.setOneQ(state, 2, wp.y_m);
  scene_->system.realize(state, SimTK::Stage::Position);
}

void Executor::wait(double seconds) {
  const double end = integrator_->getTime() + seconds;
  while (integrator_->getTime() < end - 1e-9) {
    step_to(std::min(end, integrator_->getTime() + options_.control_period_s));
    sleep_resting_products();
    record_trajectory();
    record_video();
  }
}

double Executor::command_drive(std::size_t robot, const control::PlanarPose& to) {
  const auto& g = store_.world().geometry;
  const control::PlanarPose truly_to = odometry_[robot].drive(to);
  const double duration =
      controllers_->targets(robot).base.move(integrator_->getTime(), base_pose(robot), truly_to, g.base_speed_mps,
                                             g.base_acceleration_mps2, g.base_turn_rate_radps);
  reinitialize();
  return duration;
}

void Executor::drive(std::size_t robot, const control::PlanarPose& to) { wait(command_drive(robot, to)); }

Transform Executor::belief_to_truth(std::size_t robot) const {
  return planar3(base_pose(robot)) * ~planar3(odometry_[robot].believed());
}

double Executor::localize(std::size_t robot, const std::string& table, const control::PlanarPose& target) {
  if (!scenario_.localization) return 0;
  auto& localizer = localizers_[robot];
  const auto centre = perception::landmarks_centre(localizer.landmarks(), table);
  if (!centre) return 0;
  const auto& r = scene_->robots()[robot];
  const std::string rname = r.name;
  auto& odometry = odometry_[robot];
  localizer.add_odometry(odometry.believed(), odometry.travelled_m() - travelled_at_node_[robot]);
  travelled_at_node_[robot] = odometry.travelled_m();
  // The head aims where the robot believes the landmarks are: between them, then at each (the
  // arm, holding a product, may hide one of them from the first view).
  std::vector<Vec3> aims = {*centre};
  for (const auto& l : localizer.landmarks())
    if (l.table == table) aims.push_back(l.pose_ground_tag.p());
  std::set<int> ids;
  int seen = 0;
  for (const Vec3& aim : aims) {
    View view = eyes_->glance(*scene_, integrator_->getState(), r, belief_to_truth(robot) * aim);
    const Transform pose_base_camera = ~planar3(base_pose(robot)) * view.pose_ground_camera;
    std::vector<perception::Detection> fresh;
    for (const auto& d : view.detections)
      if (d.landmark && !ids.count(d.id)) fresh.push_back(d), ids.insert(d.id);
    const int added = localizer.add_sightings(fresh, pose_base_camera);
    seen += added;
    if (added > 0)
      save_frame(view, fmt::format("t = {:.2f} s: {} localizes by the landmarks of '{}'", integrator_->getTime(), rname,
                                   table));
    if (ids.size() >= aims.size() - 1) break;
  }
  auto estimate = localizer.estimate();
  if (!estimate) {
    log(fmt::format("{}: sees no landmark of '{}': its odometry stands", rname, table));
    return 0;
  }
  const control::PlanarPose truth = base_pose(robot);
  auto off = [&](const control::PlanarPose& p) { return std::hypot(p.x_m - truth.x_m, p.y_m - truth.y_m); };
  const double sigma_m = std::sqrt(estimate->covariance(0, 0) + estimate->covariance(1, 1));
  const double sigma_rad = std::sqrt(estimate->covariance(2, 2));
  if (sigma_m > kLocalizeSigmaM || sigma_rad > kLocalizeSigmaRad) {
    // One landmark (the other hidden, by the product held) fixes the pose poorly: odometry stands.
    log(
        fmt::format("{}: {} landmark sightings of '{}' leave its pose uncertain (sigma {:.1f} mm, {:.2f} deg): its "
                    "odometry stands",
                    rname, seen, table, sigma_m * 1000, sigma_rad * 180 / SimTK::Pi));
    return 0;
  }
  const double before = off(odometry.believed()), after = off(estimate->pose_ground_base);
  odometry.correct(estimate->pose_ground_base);
  ++result_.localizations;
  result_.max_belief_error_before_m = std::max(result_.max_belief_error_before_m, before);
  result_.max_belief_error_after_m = std::max(result_.max_belief_error_after_m, after);
  const control::PlanarPose& now = estimate->pose_ground_base;
  const double gap = std::hypot(target.x_m - now.x_m, target.y_m - now.y_m);
  const double turn = std::abs(perception::wrap_angle(target.yaw_rad - now.yaw_rad));
  log(fmt::format(
      "{}: localizes by {} landmark sightings of '{}' (sigma {:.1f} mm, {:.2f} deg): its belief was "
      "{:.1f} mm off, now {:.1f} mm; {:.1f} mm and {:.2f} deg from '{}'s pose{}",
      rname, seen, table, sigma_m * 1000, sigma_rad * 180 / SimTK::Pi, before * 1000, after * 1000, gap * 1000,
      turn * 180 / SimTK::Pi, table, gap > kLocalizeToleranceM || turn > kLocalizeToleranceRad ? ": corrects" : ""));
  if (gap <= kLocalizeToleranceM && turn <= kLocalizeToleranceRad) return 0;
  return command_drive(robot, target);
}

void Executor::point_head(std::size_t robot, const perception::HeadAim& aim, double seconds) {
  const auto& r = scene_->robots()[robot];
  auto& targets = controllers_->targets(robot);
  const double now = integrator_->getTime();
  for (auto [joint, q] : {std::pair{r.head_pan, aim.pan}, std::pair{r.head_tilt, aim.tilt}}) {
    double from, v;
    targets.joints[joint].evaluate(now, from, v);
    targets.joints[joint] = control::JointMove{from, q, now, seconds};
  }
}

View Executor::look_at(std::size_t robot, const Vec3& target, double seconds) {
  const auto& r = scene_->robots()[robot];
  point_head(robot, perception::aim_head(*scene_, integrator_->getState(), r, target), seconds * 0.8);
  reinitialize();
  wait(seconds);
  return eyes_->look(*scene_, integrator_->getState(), r, target);
}

std::string Executor::save_frame(const View& view, const std::string& caption) {
  if (options_.run_dir.empty() || !options_.frames) return "";
  fs::path file = fs::path(options_.run_dir) / "frames" / fmt::format("look_{:03d}.png", ++frame_count_);
  std::error_code ec;
  fs::create_directories(file.parent_path(), ec);
  const cv::Mat annotated = eyes_->annotate(view, caption);
  record_video(&annotated);
  if (!report::write_png(file.string(), annotated)) return "";
  return file.string();
}

bool Executor::on_top(const knowledge::Table& table, const Vec3& p) const {
  const Vec3 local = ~world::Scene::pose_ground_table_top(table) * p;
  const double half = store_.world().geometry.product_size_m / 2;
  return std::abs(local[0]) <= table.depth_m / 2 && std::abs(local[1]) <= table.width_m / 2 &&
         std::abs(local[2] - half) < 0.02;
}

Sighting Executor::sighting(std::size_t robot, const Seen& s) {
  const auto& world = store_.world();
  Sighting g;
  g.tag = s.tag;
  // The error against the truth is the camera's own; the robot knows the product where its
  // belief of its own pose puts it.
  if (const world::SceneProduct* body = scene_->product(s.tag))
    g.error_m = (s.pose_ground_product.p() - scene_->pose_ground_product(integrator_->getState(), *body).p()).norm();
  const Transform believed = ~belief_to_truth(robot) * s.pose_ground_product;
  const Vec3 p = believed.p();
  g.x_m = p[0], g.y_m = p[1], g.z_m = p[2], g.yaw_rad = yaw_of(believed.R());
  g.listed = listed_mass_.count(s.tag) > 0;
  for (const auto& t : world.tables)
    if (on_top(t, p)) g.table = t.name;
  if (!g.table.empty()) {
    double best = 1e9;
    for (const auto& row : answers("slot(" + dl_symbol(g.table) + ", S, X, Y)")) {
      const double d = (slot_pose(*world.table(g.table), std::stoi(row[0])).p() - p).norm();
      if (d < best) best = d, g.slot = std::stoi(row[0]);
    }
  }
  return g;
}

std::optional<std::vector<Sighting>> Executor::snapshot(const std::string& waypoint, const std::string& table_name,
                                                        const std::string& png) {
  const auto& world = store_.world();
  const knowledge::Waypoint* wp = world.waypoint(waypoint);
  const knowledge::Table* table = world.table(table_name);
  if (!wp) diag_->error({}, "unknown waypoint '" + waypoint + "'");
  if (!table) diag_->error({}, "unknown table '" + table_name + "'");
  if (!wp || !table) return std::nullopt;
  const auto& robot = scene_->robots().front();
  State state = integrator_->getState();
  place_base(state, robot, *wp);
  const Vec3 aim = eyes_->table_aims(*table).front();
  View view = eyes_->glance(*scene_, state, robot, aim);
  std::vector<Seen> seen;
  accumulate(seen, view);
  std::vector<Sighting> out;
  for (const auto& s : seen) out.push_back(sighting(0, s));
  if (!report::write_png(png, eyes_->annotate(view, fmt::format("{} at '{}' looks at '{}': {} tags", robot.name,
                                                                waypoint, table_name, view.detections.size())))) {
    diag_->error({}, "cannot write '" + png + "'");
    return std::nullopt;
  }
  return out;
}

std::optional<Survey> Executor::survey() {
  const auto& world = store_.world();
  const knowledge::Table* table = world.table(world.delivery_table);
  const knowledge::Waypoint* wp = table ? world.waypoint(table->waypoint) : nullptr;
  if (!wp || scene_->robots().empty()) {
    diag_->error({}, "the world has no delivery table to look at");
    return std::nullopt;
  }
  const std::size_t r = 0;
  const std::string rname = scene_->robots()[r].name;
  Survey out;
  out.robot = rname;
  out.table = table->name;
  out.waypoint = table->waypoint;
  const double t0 = integrator_->getTime();
  std::vector<std::string> changes;
  // The robot looks from the table's waypoint: it drives there from wherever it stands.
  auto at = answers("now_robot_at(" + dl_symbol(rname) + ", W)");
  if (at.empty() || at[0][0] != table->waypoint) {
    const control::PlanarPose there{wp->x_m, wp->y_m, wp->yaw_rad};
    drive(r, there);
    wait(localize(r, table->name, there));
    if (!at.empty()) tell("robot_position", {dl_symbol(rname), dl_symbol(at[0][0])}, false, changes);
    tell("robot_left_start", {dl_symbol(rname)}, true, changes);
    tell("robot_position", {dl_symbol(rname), dl_symbol(table->waypoint)}, true, changes);
    evaluate();
    log(fmt::format("{}: drove from '{}' to '{}' to look at '{}'", rname, at.empty() ? "?" : at[0][0], table->waypoint,
                    table->name));
  }
  // What the knowledge base expects there; the robot looks until it has seen all of it or has
  // looked everywhere: the top's centre, its quarters, then the same from a step to each side.
  std::set<std::string> expected;
  for (const auto& row : answers("now_on(P, " + dl_symbol(table->name) + ", _)")) expected.insert(row[0]);
  std::vector<Seen> seen;
  auto missing = [&] {
    std::vector<std::string> left;
    for (const auto& tag : expected)
      if (std::none_of(seen.begin(), seen.end(), [&](const Seen& s) { return s.tag == tag; })) left.push_back(tag);
    return left;
  };
  const std::vector<Vec3> aims = eyes_->table_aims(*table);
  bool stepped_aside = false;
  for (double aside : {0.0, kStepAsideM, -kStepAsideM}) {
    if (aside != 0) {
      drive(r, control::PlanarPose{wp->x_m - aside * std::sin(wp->yaw_rad), wp->y_m + aside * std::cos(wp->yaw_rad),
                                   wp->yaw_rad});
      stepped_aside = true;
      log(fmt::format("{}: steps {:.2f} m to the {} to look again ({} not seen yet)", rname, std::abs(aside),
                      aside > 0 ? "left" : "right", missing().size()));
    }
    for (const Vec3& aim : aims) {
      View view = look_at(r, aim, kLookSeconds);
      ++out.views;
      accumulate(seen, view);
      std::string file = save_frame(view, fmt::format("t = {:.2f} s: {} looks at '{}': {} tags", integrator_->getTime(),
                                                      rname, table->name, view.detections.size()));
      if (!file.empty()) out.frames.push_back(file);
      if (missing().empty()) break;
    }
    if (missing().empty()) break;
  }
  if (stepped_aside) {
    const control::PlanarPose there{wp->x_m, wp->y_m, wp->yaw_rad};
    drive(r, there);
    wait(localize(r, table->name, there));
  }
  // What was seen becomes knowledge: each product where it stands (the nearest slot of its table).
  for (const auto& s : seen) {
    Sighting g = sighting(r, s);
    if (!g.table.empty()) {
      tell("seen",
           {dl_symbol(g.tag), dl_symbol(g.table), std::to_string(g.slot), real(g.x_m), real(g.y_m), real(g.z_m),
            real(g.yaw_rad)},
           true, changes);
    }
    log(fmt::format("{}: sees '{}'{} at ({:.3f}, {:.3f}, {:.3f}){}, {:.1f} mm from where it is", rname, g.tag,
                    g.listed ? "" : " (not in the product list)", g.x_m, g.y_m, g.z_m,
                    g.table.empty() ? " on no table" : fmt::format(" on '{}' slot {}", g.table, g.slot),
                    g.error_m * 1000));
    out.seen.push_back(g);
  }
  tell("surveyed", {dl_symbol(table->name)}, true, changes);
  evaluate();
  out.not_seen = missing();
  for (const auto& tag : out.not_seen)
    log(fmt::format("{}: '{}' is listed but not on '{}' ({} views)", rname, tag, table->name, out.views));
  out.facts = changes;
  out.seconds = integrator_->getTime() - t0;
  result_.survey = out;
  write_map(fmt::format("t = {:.2f} s: {} looked at '{}'", integrator_->getTime(), rname, table->name));
  return out;
}

bool Executor::plan_pick(std::size_t robot) {
  Activity& a = activities_[robot];
  const std::string rname = scene_->robots()[robot].name;
  const auto& r = scene_->robots()[robot];
  std::vector<std::string>& changes = a.record.changed_facts;
  const knowledge::Table* table = store_.world().table(a.table);
  auto find = [&](const View& v) -> std::optional<Transform> {
    for (const auto& s : v.products)
      if (s.tag == a.product && on_top(*table, s.pose_ground_product.p())) return s.pose_ground_product;
    return std::nullopt;
  };
  // Frames of the first look and the last (a robot that looks again and again saves two).
  const bool keep = a.looks == 0 || a.looks + 1 == kPickLooks;
  View view = eyes_->look(*scene_, integrator_->getState(), r, belief_to_truth(robot) * a.believed);
  if (keep)
    save_frame(view, fmt::format("t = {:.2f} s: {} looks for '{}' on '{}'", integrator_->getTime(), rname, a.product,
                                 a.table));
  std::optional<Transform> perceived = find(view);
  int views = 1;
  if (!perceived) {
    // Looking around the table's top (glances: the head turns within the look's time).
    for (const Vec3& aim : eyes_->table_aims(*table)) {
      View v = eyes_->glance(*scene_, integrator_->getState(), r, aim);
      ++views;
      if (keep)
        save_frame(v, fmt::format("t = {:.2f} s: {} looks around '{}' for '{}'", integrator_->getTime(), rname, a.table,
                                  a.product));
      if ((perceived = find(v))) break;
    }
  }
  bool from_before = false;
  if (!perceived && a.seen_before) {
    // Hidden from here (the robot saw it from elsewhere when it looked over the table): the pick
    // goes to the pose seen then; a grasp that finds nothing there reports it missing.
    log(fmt::format("{}: '{}' is not in view from here ({} views): grasps it where it was seen", rname, a.product,
                    views));
    perceived = belief_to_truth(robot) * *a.seen_before;
    from_before = true;
  }
  if (!perceived && ++a.looks < kPickLooks) {
    // Something may be in the way (another robot's arm): the robot looks again a little later.
    log(fmt::format("{}: '{}' is not in view on '{}' ({} views): looks again in {:.1f} s", rname, a.product, a.table,
                    views, kLookSeconds));
    a.phases.push_back(Phase{"look", integrator_->getTime() + kLookSeconds, {}, -1});
    return true;
  }
  if (!perceived) {
    log(fmt::format("{}: '{}' is not in view on '{}' ({} views, {} looks)", rname, a.product, a.table, views, a.looks));
    tell("found_missing", {dl_symbol(a.product)}, true, changes);
    evaluate();
    replan_needed("'" + a.product + "' is not on '" + a.table + "' where the knowledge base has it");
    finish(robot, "product not seen on " + a.table);
    return false;
  }
  const State& state = integrator_->getState();
  if (const world::SceneProduct* body = scene_->product(a.product)) {
    a.record.perception_error_m = (perceived->p() - scene_->pose_ground_product(state, *body).p()).norm();
    log(fmt::format("{}: {} '{}' at ({:.3f}, {:.3f}, {:.3f}), {:.1f} mm from where it is", rname,
                    from_before ? "had seen" : "sees", a.product, perceived->p()[0], perceived->p()[1],
                    perceived->p()[2], a.record.perception_error_m * 1000));
  }
  // The arm's motion to the pose seen: above it, down to it, grip, lift, weigh, back home.
  Transform grasp = grasp_orientation_pose(robot, perceived->p(), yaw_of(perceived->R()));
  Transform above(grasp.R(), grasp.p() + Vec3(0, 0, 0.15));
  Transform lifted(grasp.R(), grasp.p() + Vec3(0, 0, 0.20));
  auto q_above = solve_arm(robot, above, arm_q(robot));
  auto q_grasp = q_above ? solve_arm(robot, grasp, *q_above) : std::nullopt;
  auto q_lift = q_grasp ? solve_arm(robot, lifted, *q_grasp) : std::nullopt;
  if (!q_lift) {
    tell("out_of_reach", {dl_symbol(a.product)}, true, changes);
    evaluate();
    replan_needed("'" + a.product + "' is out of the arm's reach");
    finish(robot, "out of reach");
    return false;
  }
  const double half = store_.world().geometry.product_size_m / 2;
  // The approach ends when planned, unless looking again took its time.
  double t0 = std::max(a.record.start_s, integrator_->getTime() - pick_look_seconds());
  auto add = [&](const std::string& name, std::vector<double> q, double finger) {
    t0 += phase_seconds("pick", name);
    a.phases.push_back(Phase{name, t0, std::move(q), finger});
  };
  add("approach", *q_above, half + 0.015);
  add("descend", *q_grasp, -1);
  add("grip", {}, half - 0.001);
  add("lift", *q_lift, -1);
  add("weigh", {}, -1);
  add("retract", model::arm_carry_q(), -1);
  return true;
}

void Executor::load_plan(const planner::Plan& plan, double offset_s) {
  for (auto& q : queues_) q.clear();
  planner::Plan shifted;
  for (const auto& step : plan.steps) {
    if (step.args.empty()) continue;
    std::size_t r = robot_index(step.args[0]);
    if (r >= queues_.size()) continue;
    queues_[r].emplace_back(step, offset_s + step.time);
    planner::PlanStep s = step;
    s.time += offset_s;
    shifted.steps.push_back(s);
  }
  result_.plans.push_back(shifted);
}

void Executor::replan_needed(const std::string& reason) {
  if (replan_reason_.empty()) replan_reason_ = reason;
}

bool Executor::start_action(std::size_t robot, const planner::PlanStep& step, double planned_start) {
  const auto& world = store_.world();
  const std::string rname = scene_->robots()[robot].name;
  Activity& a = activities_[robot];
  std::string text = "(" + step.action;
  for (const auto& x : step.args) text += " " + x;
  text += ")";
  double now = integrator_->getTime();
  a = Activity{};
  a.step = step;
  a.record.robot = rname;
  a.record.text = text;
  a.record.action = step.action;
  a.record.args = step.args;
  a.record.planned_start_s = planned_start;
  a.record.planned_duration_s = step.duration;
  a.record.start_s = now;
  std::vector<std::string>& changes = a.record.changed_facts;
  auto fail = [&](const std::string& why) {
    a.busy = true;
    finish(robot, why);
    return true;
  };
  // A precondition the knowledge base refuses: remembered, so that a step that waits too long
  // names what it waited for.
  auto refused = [&](const std::string& query, bool wanted = true) {
    if (holds(query) == wanted) return false;
    waiting_on_[robot] = wanted ? query + " does not hold" : query + " holds";
    return true;
  };
  waiting_on_[robot].clear();
  if (step.action == "move" && step.args.size() == 3) {
    if (refused("now_robot_at(" + dl_symbol(rname) + ", " + dl_symbol(step.args[1]) + ")")) return false;
    const knowledge::Waypoint* from = world.waypoint(step.args[1]);
    const knowledge::Waypoint* to = world.waypoint(step.args[2]);
    if (!from || !to) return fail("unknown waypoint");
    tell("robot_position", {dl_symbol(rname), dl_symbol(step.args[1])}, false, changes);
    tell("robot_left_start", {dl_symbol(rname)}, true, changes);
    evaluate();
    const double duration = command_drive(robot, control::PlanarPose{to->x_m, to->y_m, to->yaw_rad});
    a.phases.push_back(Phase{"drive", now + duration, {}, -1});
    a.busy = true;
    return true;
  }
  if (step.action == "pick" && step.args.size() == 4) {
    const std::string& p = step.args[1];
    const std::string& t = step.args[2];
    if (refused("now_robot_at(" + dl_symbol(rname) + ", " + dl_symbol(step.args[3]) + ")") ||
        refused("now_on(" + dl_symbol(p) + ", " + dl_symbol(t) + ", _)") ||
        refused("now_held(" + dl_symbol(rname) + ", _)", false))
      return false;
    a.product = p;
    a.table = t;
    // Where the knowledge base has the product: where the robot saw it when it looked over the
    // table (unless it has been moved since), else its slot's centre.
    auto rows = holds("left_delivery(" + dl_symbol(p) + ")")
                    ? std::vector<std::vector<std::string>>{}
                    : answers("seen(" + dl_symbol(p) + ", " + dl_symbol(t) + ", _, X, Y, Z, Yaw)");
    if (!rows.empty()) {
      a.believed = Vec3(std::stod(rows[0][0]), std::stod(rows[0][1]), std::stod(rows[0][2]));
      a.seen_before = Transform(Rotation(std::stod(rows[0][3]), SimTK::ZAxis), a.believed);
    } else {
      auto slot = answers("now_on(" + dl_symbol(p) + ", " + dl_symbol(t) + ", S)");
      a.believed = slot_pose(*world.table(t), slot.empty() ? 0 : std::stoi(slot[0][0])).p();
    }
    // The pick starts by looking at the product (the head turns while the arm waits): the arm's
    // motion is planned to the pose seen when the look ends (plan_pick), within the approach's
    // time.
    const double look_s = pick_look_seconds();
    a.phases.push_back(Phase{"look", now + look_s, {}, -1});
    a.busy = true;
    perception::HeadAim aim = perception::aim_head(*scene_, integrator_->getState(), scene_->robots()[robot],
                                                   belief_to_truth(robot) * a.believed);
    point_head(robot, aim, look_s * 0.8);
    reinitialize();
    return true;
  }
  if (step.action == "place" && step.args.size() == 4) {
    const std::string& p = step.args[1];
    const std::string& t = step.args[2];
    if (refused("now_held(" + dl_symbol(rname) + ", " + dl_symbol(p) + ")") ||
        refused("now_robot_at(" + dl_symbol(rname) + ", " + dl_symbol(step.args[3]) + ")"))
      return false;
    if (!holds("goal_on(" + dl_symbol(p) + ", " + dl_symbol(t) + ")")) {
      replan_needed("'" + p + "' no longer belongs on '" + t + "'");
      return false;
    }
    // The lowest free slot that no other robot is placing on.
    int slot = -1;
    for (const auto& row : answers("free_slot(" + dl_symbol(t) + ", S)"))
      if (!reserved_.count({t, std::stoi(row[0])})) {
        slot = std::stoi(row[0]);
        break;
      }
    if (slot < 0) {
      replan_needed("'" + t + "' has no free slot");
      return false;
    }
    a.product = p;
    a.table = t;
    a.slot = slot;
    reserved_.insert({t, slot});
    const knowledge::Table* table = world.table(t);
    Transform target = slot_pose(*table, slot);
    target.updP() += Vec3(0, 0, 0.003);  // released just above the top
    const auto& targets = controllers_->targets(robot);
    // Tool pose that puts the product there, keeping the grasp's offset; the product's yaw
    // aligned with the table (the tool yaw nearest its present one, among the four).
    Transform tcp_now = pose_ground_tcp(robot, integrator_->getState());
    double yaw_now = yaw_of((tcp_now * targets.pose_tcp_product).R());
    // The slot is where the map has it; the arm reaches it relative to where the robot believes
    // it stands.
    const Transform belief = belief_to_truth(robot);
    target = belief * target;
    Transform want_product(Rotation(nearest_quarter_turn(table->yaw_rad + yaw_of(belief.R()), yaw_now), SimTK::ZAxis),
                           target.p());
    Transform tcp_place = want_product * ~targets.pose_tcp_product;
    Transform tcp_above(tcp_place.R(), tcp_place.p() + Vec3(0, 0, 0.15));
    auto q_above = solve_arm(robot, tcp_above, arm_q(robot));
    auto q_place = q_above ? solve_arm(robot, tcp_place, *q_above) : std::nullopt;
    if (!q_place) {
      reserved_.erase({t, slot});
      replan_needed("slot " + std::to_string(slot) + " of '" + t + "' is out of the arm's reach");
      return fail("out of reach");
    }
    double t0 = now;
    auto add = [&](const std::string& name, std::vector<double> q, double finger) {
      t0 += phase_seconds("place", name);
      a.phases.push_back(Phase{name, t0, std::move(q), finger});
    };
    add("approach", *q_above, -1);
    add("descend", *q_place, -1);
    add("release", {}, store_.world().geometry.product_size_m / 2 + 0.015);
    add("retract", model::arm_stow_q(), -1);
    a.busy = true;
    Phase& first = a.phases.front();
    start_joint_moves(robot, first.arm_q, first.finger_q, phase_seconds("place", "approach"));
    reinitialize();
    return true;
  }
  return fail("unknown action '" + step.action + "'");
}

void Executor::advance(std::size_t robot) {
  Activity& a = activities_[robot];
  if (!a.busy || a.phases.empty()) return;
  double now = integrator_->getTime();
  Phase& phase = a.phases.front();
  auto& targets = controllers_->targets(robot);
  if (phase.name == "weigh" && targets.holding) {
    // The wrist's reading over the still second half of the phase.
    if (now >= phase.end_s - phase_seconds("pick", "weigh") / 2) {
      State state = integrator_->getState();
      scene_->system.realize(state, SimTK::Stage::Velocity);
      a.weigh_samples.push_back(controllers_->grasp_force(state, robot)[2] / 9.81);
    }
  }
  if (now + 1e-9 < phase.end_s) return;
  std::vector<std::string>& changes = a.record.changed_facts;
  const std::string rname = scene_->robots()[robot].name;
  const State& state = integrator_->getState();
  if (phase.name == "drive") {
    tell("robot_position", {dl_symbol(rname), dl_symbol(a.step.args[2])}, true, changes);
    evaluate();
    const control::PlanarPose truth = base_pose(robot), belief = odometry_[robot].believed();
    const double off = std::hypot(truth.x_m - belief.x_m, truth.y_m - belief.y_m);
    if (off > 0.001)
      log(
          fmt::format("{}: believes it stands at ({:.3f}, {:.3f}, {:.2f} deg), truly at ({:.3f}, {:.3f}, {:.2f} deg): "
                      "{:.1f} mm off",
                      rname, belief.x_m, belief.y_m, belief.yaw_rad * 180 / SimTK::Pi, truth.x_m, truth.y_m,
                      truth.yaw_rad * 180 / SimTK::Pi, off * 1000));
    // At a table the robot localizes, and drives onto its waypoint if it is not there.
    const knowledge::Waypoint* wp = store_.world().waypoint(a.step.args[2]);
    for (const auto& t : store_.world().tables)
      if (wp && t.waypoint == wp->name) {
        const double correction = localize(robot, t.name, control::PlanarPose{wp->x_m, wp->y_m, wp->yaw_rad});
        if (correction > 0) a.phases.push_back(Phase{"correct", now + correction, {}, -1});
        break;
      }
  } else if (phase.name == "look") {
    if (!plan_pick(robot)) return;
  } else if (phase.name == "descend") {
    // How close the tool came to its target, for the report.
    Transform tcp = pose_ground_tcp(robot, state);
    std::vector<double> q = arm_q(robot);
    State want = state;
    const auto& r = scene_->robots()[robot];
    for (std::size_t i = 0; i < r.arm_joints.size(); ++i)
      model::set_joint_q(scene_->matter, want, r.model.joints[r.arm_joints[i]], phase.arm_q[i]);
    scene_->system.realize(want, SimTK::Stage::Position);
    double error = (pose_ground_tcp(robot, want).p() - tcp.p()).norm();
    result_.max_tcp_error_m = std::max(result_.max_tcp_error_m, error);
  } else if (phase.name == "grip") {
    const world::SceneProduct* body = scene_->product(a.product);
    Transform tcp = pose_ground_tcp(robot, state);
    Transform rel = ~tcp * scene_->pose_ground_product(state, *body);
    // Between the fingers: centred on the tool within a few millimetres, at the fingertips' height.
    if (std::abs(rel.p()[0]) > 0.015 || std::abs(rel.p()[1]) > 0.01 || std::abs(rel.p()[2]) > 0.02) {
      log(fmt::format("{}: '{}' is not between the fingers (offset {:.3f} {:.3f} {:.3f} m)", rname, a.product,
                      rel.p()[0], rel.p()[1], rel.p()[2]));
      tell("found_missing", {dl_symbol(a.product)}, true, changes);
      evaluate();
      replan_needed("the grasp of '" + a.product + "' failed");
      mishandled_.insert(a.product);
      finish(robot, "grasp failed");
      return;
    }
    log(fmt::format("{}: the grasp of '{}' holds (offset {:.3f} {:.3f} {:.3f} m)", rname, a.product, rel.p()[0],
                    rel.p()[1], rel.p()[2]));
    State& adv = integrator_->updAdvancedState();
    scene_->matter.getMobilizedBody(body->body).unlock(adv);
    targets.holding = true;
    targets.held_body = body->body;
    targets.pose_tcp_product = rel;
    targets.believed_mass_kg = listed_mass_.count(a.product) ? listed_mass_[a.product] : body->mass_kg;
    reinitialize();
  } else if (phase.name == "weigh" && !a.weigh_samples.empty()) {
    double sum = 0;
    for (double m : a.weigh_samples) sum += m;
    std::normal_distribution<double> noise(0, scenario_.weighing_noise_kg);
    double kg = sum / a.weigh_samples.size() + (scenario_.weighing_noise_kg > 0 ? noise(rng_) : 0.0);
    kg = std::max(0.0, std::round(kg * 1000) / 1000);
    std::string before = goal_table(a.product);
    tell("weighed", {dl_symbol(a.product), real(kg)}, true, changes);
    evaluate();
    std::string after = goal_table(a.product);
    targets.believed_mass_kg = kg;
    double listed = listed_mass_.count(a.product) ? listed_mass_[a.product] : 0;
    log(fmt::format("{}: weighed '{}': {:.3f} kg (listed {:.3f} kg)", rname, a.product, kg, listed));
    if (before != after) {
      log(fmt::format("knowledge base: '{}' now goes to '{}' instead of '{}'", a.product,
                      after.empty() ? "(nowhere)" : after, before));
      changes.push_back("goal_on(\"" + a.product + "\", \"" + before + "\") -> \"" + after + "\"");
      replan_needed(fmt::format("'{}' weighs {:.3f} kg: its table changed from '{}' to '{}'", a.product, kg, before,
                                after.empty() ? "(none)" : after));
    }
  }
  a.phases.pop_front();
  if (!a.phases.empty()) {
    Phase& next = a.phases.front();
    double duration = next.end_s - now;
    if (next.name == "release") {
      targets.holding = false;
      reinitialize();
    }
    start_joint_moves(robot, next.arm_q.empty() ? arm_q(robot) : next.arm_q, next.finger_q, duration);
    if (next.arm_q.empty()) {
      // Hold where the previous phase ended.
      const auto& r = scene_->robots()[robot];
      for (int j : r.arm_joints) {
        double q, v;
        targets.joints[j].evaluate(now, q, v);
        targets.joints[j] = control::JointMove{q, q, now, 0};
      }
    }
    reinitialize();
    return;
  }
  // The action is done: its effects.
  if (a.step.action == "pick") {
    for (const auto& row : answers("placed_at(" + dl_symbol(a.product) + ", T, S)"))
      tell("placed_at", {dl_symbol(a.product), dl_symbol(row[0]), row[1]}, false, changes);

    tell("held", {dl_symbol(rname), dl_symbol(a.product)}, true, changes);
    evaluate();
  } else if (a.step.action == "place") {
    const world::SceneProduct* body = scene_->product(a.product);
    std::string where = scene_->resting_place(state, *body);
    tell("held", {dl_symbol(rname), dl_symbol(a.product)}, false, changes);
    if (where == a.table) {
      tell("placed_at", {dl_symbol(a.product), dl_symbol(a.table), std::to_string(a.slot)}, true, changes);
      evaluate();
    } else {
      tell("found_missing", {dl_symbol(a.product)}, true, changes);
      evaluate();
      replan_needed("'" + a.product + "' did not come to rest on '" + a.table + "'");
      mishandled_.insert(a.product);
      finish(robot, "released but not resting on " + a.table + (where.empty() ? "" : " (on " + where + ")"));
      return;
    }
  }
  finish(robot, "ok");
}

void Executor::finish(std::size_t robot, const std::string& outcome) {
  Activity& a = activities_[robot];
  double now = integrator_->getTime();
  a.record.end_s = now;
  a.record.outcome = outcome;
  a.busy = false;
  if (a.slot >= 0) reserved_.erase({a.table, a.slot});
  double executed = a.record.end_s - a.record.start_s;
  std::string line =
      fmt::format("{} {} planned {:.3f}+{:.3f} executed {:.3f}+{:.3f}: {}", a.record.robot, a.record.text,
                  a.record.planned_start_s, a.record.planned_duration_s, a.record.start_s, executed, outcome);
  if (!a.record.changed_facts.empty()) {
    line += " |";
    for (const auto& c : a.record.changed_facts) line += " " + c;
  }
  log(line);
  if (options_.progress)
    options_.progress(fmt::format("[{:8.2f} s] {} {}: {} ({:.2f} s, planned {:.2f} s)", now, a.record.robot,
                                  a.record.text, outcome, executed, a.record.planned_duration_s));
  if (outcome == "ok" && executed > a.record.planned_duration_s * (1 + options_.overrun_fraction) + 0.5)
    replan_needed(
        fmt::format("{} overran: {:.2f} s instead of {:.2f} s", a.record.text, executed, a.record.planned_duration_s));
  result_.actions.push_back(a.record);
  write_map(fmt::format("t = {:.2f} s: {} {}", now, a.record.text, outcome));
}

bool Executor::replan() {
  ++result_.replans;
  log("replan " + std::to_string(result_.replans) + ": " + replan_reason_);
  if (options_.progress) options_.progress("replanning: " + replan_reason_);
  replan_reason_.clear();
  reserved_.clear();
  reasoner::Diagnostics diag;
  auto generated = planner::problem_from_query(store_, "goal_on(P, T)", planner::DomainStyle::Clean, diag);
  if (!generated) {
    log("replan failed: " + diag.format_all(false));
    return false;
  }
  planner::pddl::Domain domain;
  planner::pddl::Problem problem;
  if (!planner::read_task(planner::domain_file(planner::DomainStyle::Clean), "replan.pddl", &generated->pddl, domain,
                          problem, diag)) {
    log("replan failed: " + diag.format_all(false));
    return false;
  }
  planner::SearchOptions search;
  search.time_limit_s = options_.plan_time_limit_s;
  search.known_bound = planner::store_makespan_bound(problem);
  auto solution = planner::solve(domain, problem, search, diag);
  if (!solution || !solution->valid()) {
    log("replan failed: no valid plan for the remaining goals");
    return false;
  }
  log(fmt::format("replan {}: {} steps, makespan {:.3f} (bound {:.3f})", result_.replans, solution->plan.steps.size(),
                  solution->makespan, solution->makespan_bound));
  load_plan(generated->with_kb_names(solution->plan), integrator_->getTime() + 0.01);
  return true;
}

void Executor::record_trajectory() {
  if (!trajectory_.is_open()) return;
  double now = integrator_->getTime();
  if (now + 1e-9 < next_trajectory_s_) return;
  next_trajectory_s_ = now + options_.trajectory_period_s;
  const State& state = integrator_->getState();
  std::string row = fmt::format("{:.3f}", now);
  for (std::size_t r = 0; r < scene_->robots().size(); ++r) {
    const auto& robot = scene_->robots()[r];
    const SimTK::MobilizedBody& base = scene_->matter.getMobilizedBody(robot.model.joints[robot.base_joint].body);
    row +=
        fmt::format("\t{:.4f}\t{:.4f}\t{:.4f}", base.getOneQ(state, 1), base.getOneQ(state, 2), base.getOneQ(state, 0));
    for (int j : robot.arm_joints)
      row += fmt::format("\t{:.4f}", model::joint_q(scene_->matter, state, robot.model.joints[j]));
    row += fmt::format("\t{:.4f}", model::joint_q(scene_->matter, state, robot.model.joints[robot.finger_left]));
  }
  for (const auto& p : scene_->products()) {
    Transform pose = scene_->pose_ground_product(state, p);
    row += fmt::format("\t{:.4f}\t{:.4f}\t{:.4f}\t{:.4f}", pose.p()[0], pose.p()[1], pose.p()[2], yaw_of(pose.R()));
  }
  trajectory_ << row << "\n";
}

void Executor::record_video(const cv::Mat* frame) {
  if (!video_) return;
  if (frame) {
    video_->write(*frame);
    return;
  }
  const double now = integrator_->getTime();
  if (now + 1e-9 < next_video_s_) return;
  next_video_s_ = now + 1.0 / options_.video_fps;
  video_->write(eyes_->frame(*scene_, integrator_->getState(), scene_->robots().front()));
}

void Executor::write_map(const std::string& caption) {
  if (options_.run_dir.empty() || !options_.maps) return;
  std::map<std::string, std::string> kind_of;  // product -> kind of its goal table
  for (const auto& row : answers("goal_on(P, T), table(T, K, _)")) kind_of[row[0]] = row[2];
  ++map_count_;
  fs::path file = fs::path(options_.run_dir) / "frames" / fmt::format("map_{:03d}.png", map_count_);
  report::write_map_png(file.string(), *scene_, integrator_->getState(), kind_of, caption);
}

std::optional<ExecutionResult> Executor::run(const planner::Plan& plan) {
  auto wall0 = std::chrono::steady_clock::now();
  load_plan(plan, integrator_->getTime());
  log(fmt::format("start: {} robots, {} products in the scene, plan of {} steps", scene_->robots().size(),
                  scene_->products().size(), plan.steps.size()));
  write_map(fmt::format("t = {:.2f} s: start", integrator_->getTime()));
  const double dt = options_.control_period_s;
  double last_progress = 0;
  std::vector<double> waiting_since(activities_.size(), -1);
  while (true) {
    double now = integrator_->getTime();
    bool all_idle = true;
    for (std::size_t r = 0; r < activities_.size(); ++r) {
      if (!activities_[r].busy && replan_reason_.empty() && !queues_[r].empty()) {
        auto& [step, planned] = queues_[r].front();
        if (now + 1e-9 >= planned) {
          if (start_action(r, step, planned)) {
            queues_[r].pop_front();
            waiting_since[r] = -1;
            last_progress = now;
          } else {
            if (waiting_since[r] < 0) waiting_since[r] = now;
            if (now - waiting_since[r] > 30) {
              std::string text = "(" + step.action;
              for (const auto& x : step.args) text += " " + x;
              replan_needed("the preconditions of " + text + ") of " + scene_->robots()[r].name +
                            " did not hold for 30 s" + (waiting_on_[r].empty() ? "" : ": " + waiting_on_[r]));
            }
          }
        }
      }
      all_idle = all_idle && !activities_[r].busy;
    }
    if (!replan_reason_.empty() && all_idle) {
      if (result_.replans >= options_.max_replans) {
        result_.stop_reason =
            "stopped after " + std::to_string(result_.replans) + " replans; the next was needed: " + replan_reason_;
        log(result_.stop_reason);
        break;
      }
      if (!replan()) {
        result_.stop_reason = "replanning failed";
        break;
      }
      for (auto& w : waiting_since) w = -1;
      continue;
    }
    bool queues_empty = true;
    for (const auto& q : queues_) queues_empty = queues_empty && q.empty();
    if (all_idle && queues_empty) break;
    if (now - last_progress > 600) {
      result_.stop_reason = "nothing could start for 600 s of simulated time";
      log(result_.stop_reason);
      break;
    }
    // Step to the next control tick, or sooner to the end of a phase or a planned start, so
    // that phases last exactly their time whatever the tick.
    double next = now + dt;
    for (std::size_t r = 0; r < activities_.size(); ++r) {
      if (activities_[r].busy && !activities_[r].phases.empty()) {
        const Phase& phase = activities_[r].phases.front();
        next = std::min(next, std::max(phase.end_s, now + 1e-6));
        if (phase.name == "weigh") next = std::min(next, now + options_.weigh_period_s);
      } else if (!queues_[r].empty() && queues_[r].front().second > now + 1e-9) {
        // A planned start still to come (one already due waits for its preconditions or for a
        // replan: the next tick is soon enough).
        next = std::min(next, queues_[r].front().second);
      }
    }
    step_to(next);
    for (std::size_t r = 0; r < activities_.size(); ++r) {
      if (activities_[r].busy) last_progress = integrator_->getTime();
      advance(r);
    }
    sleep_resting_products();
    record_trajectory();
    record_video();
  }
  // Let what was just released settle, then read off where everything is.
  double settle_until = integrator_->getTime() + 0.5;
  while (integrator_->getTime() < settle_until - 1e-9) {
    step_to(integrator_->getTime() + dt);
    sleep_resting_products();
    record_trajectory();
    record_video();
  }
  const State& state = integrator_->getState();
  std::set<SimTK::MobilizedBodyIndex> held;
  for (std::size_t r = 0; r < activities_.size(); ++r)
    if (controllers_->targets(r).holding) held.insert(controllers_->targets(r).held_body);
  bool all_placed = true;
  std::vector<std::string> tags;
  for (const auto& p : store_.products()) tags.push_back(p.tag);
  for (const auto& p : scene_->products())
    if (!listed_mass_.count(p.tag)) tags.push_back(p.tag);
  for (const auto& tag : tags) {
    ProductFinal f;
    f.tag = tag;
    const world::SceneProduct* body = scene_->product(tag);
    if (!body) {
      f.place = "missing";
    } else {
      Transform pose = scene_->pose_ground_product(state, *body);
      f.x_m = pose.p()[0], f.y_m = pose.p()[1], f.z_m = pose.p()[2];
      auto [v, w] = scene_->product_speed(state, *body);
      f.resting = v < 5e-3 && w < 5e-2;
      f.place = held.count(body->body) ? "held" : scene_->resting_place(state, *body);
      if (f.place.empty()) f.place = "unknown";
      for (const auto& row : answers("placed_at(" + dl_symbol(tag) + ", T, S)"))
        if (row[0] == f.place) {
          const Vec3 slot = slot_pose(*store_.world().table(row[0]), std::stoi(row[1])).p();
          f.slot_error_m = std::hypot(pose.p()[0] - slot[0], pose.p()[1] - slot[1]);
        }
    }
    std::string goal = goal_table(tag);
    if (!goal.empty() && !(f.place == goal && f.resting)) all_placed = false;
    result_.products.push_back(f);
  }
  // A product the robot dropped or missed has no goal left (the knowledge base no longer knows
  // where it is), but the run did not do its job.
  for (const auto& tag : mishandled_) {
    all_placed = false;
    log("'" + tag + "' was mishandled: " + "a grasp missed it or it did not come to rest where released");
  }
  result_.completed = all_placed && result_.stop_reason.empty();
  result_.sim_seconds = integrator_->getTime();
  result_.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  log(fmt::format("end: {} after {:.3f} s simulated, {:.3f} s wall, {} replans",
                  result_.completed ? "every goal reached" : "not every goal reached", result_.sim_seconds,
                  result_.wall_seconds, result_.replans));
  write_map(fmt::format("t = {:.2f} s: end", result_.sim_seconds));
  return result_;
}

std::vector<std::string> integrator_names() {
  return {"rk-merson", "rk3", "rk-feldberg", "verlet", "semi-explicit-euler2", "cpodes"};
}

namespace {

/// Runs `body`; Simbody reports a failed integration (or a bad model) by exception: the
/// simulation ends with it as an error.
template <typename F>
auto guarded(const std::string& integrator, reasoner::Diagnostics& diag, F body) -> decltype(body()) {
  try {
    return body();
  } catch (const std::exception& e) {
    std::string what = e.what();
    while (!what.empty() && (what.back() == '\n' || what.back() == ' ')) what.pop_back();
    diag.error({}, "the simulation failed (integrator '" + integrator + "'): " + what);
    return {};
  }
}

}  // namespace

std::unique_ptr<Simulation> Simulation::open(knowledge::Store& store, const Scenario& scenario,
                                             const ExecuteOptions& options, reasoner::Diagnostics& diag) {
  std::unique_ptr<Simulation> sim(new Simulation());
  sim->impl_ = std::make_unique<Executor>(store, scenario, options, diag);
  if (!guarded(options.integrator, diag, [&] { return sim->impl_->set_up(); })) return nullptr;
  return sim;
}

Simulation::~Simulation() = default;

std::optional<Survey> Simulation::survey(reasoner::Diagnostics& diag) {
  impl_->set_diagnostics(diag);
  return guarded(impl_->integrator_name(), diag, [&] { return impl_->survey(); });
}

std::optional<std::vector<Sighting>> Simulation::snapshot(const std::string& waypoint, const std::string& table,
                                                          const std::string& png, reasoner::Diagnostics& diag) {
  impl_->set_diagnostics(diag);
  return guarded(impl_->integrator_name(), diag, [&] { return impl_->snapshot(waypoint, table, png); });
}

std::optional<ExecutionResult> Simulation::run(const planner::Plan& plan, reasoner::Diagnostics& diag) {
  impl_->set_diagnostics(diag);
  return guarded(impl_->integrator_name(), diag, [&] { return impl_->run(plan); });
}

}  // namespace restock::simulator::dispatch
