// Localization benchmark (not a test): how well the table landmarks bring a drifted base back,
// and what the pose graph costs.
//
//   drift     rendered looks (head camera, 640x480) from a base drifted by 1-10 cm and 0.5-4
//             degrees at each table's waypoint, the head aimed where the robot believes the
//             table's landmarks are; sightings: one tag, one look (both tags), two looks (one
//             aimed at each tag) and one look with blur 0.7 px and noise 3/255. Position and yaw
//             error after localization (median, max), looks that localized, solve time.
//   tour      the robot drives wp0 -> each table in turn, --laps times, with odometry drift
//             (3 % long, 1.5 degrees per metre, noise); its belief's error at each table without
//             localization (dead reckoning) and with it (a look, an estimate, the belief corrected).
//   graph     synthetic chains of N base nodes, a landmark pair seen every 5th: solve time
//             (CPU), iterations, factorizations and error of one batch estimate, and of the last
//             estimate when the robot estimates after every look; CHOLMOD analyses.
//
// usage: localization_bench [--trials N] [--laps N] [--seed N]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "simulator/perception/camera.h"
#include "simulator/perception/landmarks.h"
#include "simulator/perception/localization.h"
#include "simulator/perception/odometry.h"
#include "simulator/perception/tags.h"
#include "tests/simulator/store_fixture.h"

namespace {

using restock::simulator::fixture::pose3;
using restock::simulator::perception::PlanarPose;
using SimTK::Transform;
using SimTK::Vec3;
namespace perception = restock::simulator::perception;
namespace fixture = restock::simulator::fixture;
namespace knowledge = restock::knowledge;

const double kDeg = SimTK::Pi / 180;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)))];
}

double position_error(const PlanarPose& a, const PlanarPose& b) { return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m); }
double yaw_error(const PlanarPose& a, const PlanarPose& b) {
  return std::abs(perception::wrap_angle(a.yaw_rad - b.yaw_rad));
}

/// The robot's head camera in the default store, with a renderer and detectors.
struct Eyes {
  fixture::RobotAtTable at;
  perception::CameraInfo camera = fixture::head_camera();
  std::unique_ptr<perception::Renderer> clean, noisy;
  std::unique_ptr<perception::TagDetector> detector;
  std::vector<perception::Landmark> landmarks;

  explicit Eyes(knowledge::World world) : at(world, {}, world.tables[0].name) {
    restock::reasoner::Diagnostics diag;
    clean = perception::Renderer::create(camera, diag);
    perception::RenderOptions degraded;
    degraded.blur_sigma_px = 0.7;
    degraded.noise_sigma = 3;
    noisy = perception::Renderer::create(camera, diag, degraded);
    if (!clean || !noisy) {
      std::fprintf(stderr, "%s", diag.format_all().c_str());
      std::exit(1);
    }
    detector = std::make_unique<perception::TagDetector>(camera, perception::detector_options(at.world));
    landmarks = perception::table_landmarks(at.world);
  }

  /// With the base truly at `truth` and believed at `believed`, aims the head at `target_ground`
  /// (where the robot believes it is), renders, detects and adds the sightings to `localizer`.
  /// Returns how many landmark sightings it added; `keep_first` keeps only the first.
  int look(const PlanarPose& truth, const PlanarPose& believed, const Vec3& target_ground,
           perception::Localizer& localizer, bool degraded = false, bool keep_first = false) {
    at.place_base(truth);
    const Transform X = at.aim_at(pose3(truth) * (~pose3(believed) * target_ground)).first;
    const cv::Mat image = (degraded ? noisy : clean)->render(*at.scene, at.state, X);
    const Transform base_camera = *perception::pose_base_camera(*at.scene, at.state, *at.robot);
    std::vector<perception::Detection> detections = detector->detect(image, pose3(believed) * base_camera);
    detections.erase(std::remove_if(detections.begin(), detections.end(),
                                    [](const perception::Detection& d) { return !d.landmark; }),
                     detections.end());
    if (keep_first && detections.size() > 1) detections.resize(1);
    return localizer.add_sightings(detections, base_camera);
  }
};

void drift_section(Eyes& eyes, int trials, unsigned seed) {
  std::printf("\n== drift: localization error after one estimate, %d looks per row (tables in turn)\n", trials);
  std::printf("%-8s %-9s %-10s %8s %8s %9s %9s %7s %9s %9s\n", "drift", "", "sightings", "pos med", "pos max",
              "yaw med", "yaw max", "ok", "solve ms", "sigma mm");
  std::printf("%-8s %-9s %-10s %8s %8s %9s %9s %7s %9s %9s\n", "(cm)", "(deg)", "", "(mm)", "(mm)", "(deg)", "(deg)",
              "", "(median)", "(median)");
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(-SimTK::Pi, SimTK::Pi);
  const struct { double m, rad; } levels[] = {{0.01, 0.5 * kDeg}, {0.03, 1 * kDeg}, {0.05, 2 * kDeg}, {0.10, 4 * kDeg}};
  enum Mode { OneTag, OneLook, TwoLooks, Noisy };
  const char* names[] = {"one tag", "one look", "two looks", "noisy"};
  for (const auto& level : levels) {
    std::vector<double> pos[4], yaw[4], solve[4], sigma[4];
    int ok[4] = {0, 0, 0, 0};
    for (int t = 0; t < trials; ++t) {
      const knowledge::Table& table = eyes.at.world.tables[t % eyes.at.world.tables.size()];
      const knowledge::Waypoint& wp = *eyes.at.world.waypoint(table.waypoint);
      const PlanarPose believed{wp.x_m, wp.y_m, wp.yaw_rad};
      const double direction = angle(rng), sign = rng() % 2 ? 1 : -1;
      const PlanarPose truth{wp.x_m + level.m * std::cos(direction), wp.y_m + level.m * std::sin(direction),
                             perception::wrap_angle(wp.yaw_rad + sign * level.rad)};
      const Vec3 centre = *perception::landmarks_centre(eyes.landmarks, table.name);
      for (int mode = OneTag; mode <= Noisy; ++mode) {
        perception::Localizer localizer(eyes.landmarks);
        localizer.add_odometry(believed);
        if (mode == TwoLooks) {
          for (const auto& l : eyes.landmarks)
            if (l.table == table.name) eyes.look(truth, believed, l.pose_ground_tag.p(), localizer);
        } else {
          eyes.look(truth, believed, centre, localizer, mode == Noisy, mode == OneTag);
        }
        const auto estimate = localizer.estimate();
        if (!estimate) continue;
        ++ok[mode];
        pos[mode].push_back(position_error(estimate->pose_ground_base, truth) * 1000);
        yaw[mode].push_back(yaw_error(estimate->pose_ground_base, truth) / kDeg);
        solve[mode].push_back(estimate->solve_ms);
        sigma[mode].push_back(std::sqrt(estimate->covariance(0, 0) + estimate->covariance(1, 1)) * 1000);
      }
    }
    for (int mode = OneTag; mode <= Noisy; ++mode)
      std::printf("%-8.0f %-9.1f %-10s %8.2f %8.2f %9.3f %9.3f %3d/%-3d %9.3f %9.2f\n", level.m * 100, level.rad / kDeg,
                  names[mode], percentile(pos[mode], 0.5), percentile(pos[mode], 1), percentile(yaw[mode], 0.5),
                  percentile(yaw[mode], 1), ok[mode], trials, percentile(solve[mode], 0.5),
                  percentile(sigma[mode], 0.5));
  }
}

void tour_section(Eyes& eyes, int laps, unsigned seed) {
  std::printf("\n== tour: wp0 then each table in turn, %d laps; odometry 3 %% long, 1.5 deg/m, noise 3 mm/sqrt(m)\n",
              laps);
  std::printf("%-5s %-20s %10s %12s %12s %12s %12s\n", "visit", "table", "travelled", "dead reck.", "", "localized",
              "");
  std::printf("%-5s %-20s %10s %12s %12s %12s %12s\n", "", "", "(m)", "(mm)", "(deg)", "(mm)", "(deg)");
  perception::OdometryDrift drift;
  drift.scale_error = 0.03;
  drift.heading_drift_rad_per_m = 1.5 * kDeg;
  drift.noise_m_per_sqrt_m = 0.003;
  drift.noise_rad_per_sqrt_m = 0.2 * kDeg;
  drift.seed = seed;
  const knowledge::Waypoint& wp0 = *eyes.at.world.waypoint("wp0");
  const PlanarPose start{wp0.x_m, wp0.y_m, wp0.yaw_rad};
  // The same commanded moves twice: without localization, and with it.
  perception::Odometry dead(start, drift), corrected(start, drift);
  perception::Localizer localizer(eyes.landmarks);
  localizer.add_odometry(corrected.believed());
  double travelled_before = 0, worst_dead = 0, worst_localized = 0;
  int visit = 0;
  for (int lap = 0; lap < laps; ++lap)
    for (const auto& table : eyes.at.world.tables) {
      const knowledge::Waypoint& wp = *eyes.at.world.waypoint(table.waypoint);
      const PlanarPose goal{wp.x_m, wp.y_m, wp.yaw_rad};
      dead.drive(goal);
      const PlanarPose truth = corrected.drive(goal);
      localizer.add_odometry(corrected.believed(), corrected.travelled_m() - travelled_before);
      travelled_before = corrected.travelled_m();
      eyes.look(truth, corrected.believed(), *perception::landmarks_centre(eyes.landmarks, table.name), localizer);
      const auto estimate = localizer.estimate();
      if (estimate) corrected.correct(estimate->pose_ground_base);
      const double e_dead = position_error(dead.believed(), dead.truth());
      const double e_loc = position_error(corrected.believed(), corrected.truth());
      worst_dead = std::max(worst_dead, e_dead);
      worst_localized = std::max(worst_localized, e_loc);
      std::printf("%-5d %-20s %10.2f %12.1f %12.2f %12.2f %12.3f%s\n", ++visit, table.name.c_str(),
                  corrected.travelled_m(), e_dead * 1000, yaw_error(dead.believed(), dead.truth()) / kDeg, e_loc * 1000,
                  yaw_error(corrected.believed(), corrected.truth()) / kDeg, estimate ? "" : "  (no estimate)");
    }
  std::printf("worst: dead reckoning %.1f mm, localized %.2f mm (graph: %d base nodes, %d landmark sightings)\n",
              worst_dead * 1000, worst_localized * 1000, localizer.base_nodes(), localizer.landmark_sightings());
}

/// A sample of the sighting noise the localizer assumes: position from its covariance.
Vec3 sample(const perception::SightingNoise& noise, std::mt19937& rng) {
  std::normal_distribution<double> normal(0, 1);
  // Cholesky of the 3 x 3 covariance.
  const SimTK::Mat33& P = noise.position_covariance_base;
  double L[3][3] = {{0}};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c <= r; ++c) {
      double sum = P(r, c);
      for (int k = 0; k < c; ++k) sum -= L[r][k] * L[c][k];
      L[r][c] = r == c ? std::sqrt(std::max(sum, 0.0)) : sum / L[c][c];
    }
  const double z[3] = {normal(rng), normal(rng), normal(rng)};
  Vec3 out(0);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c <= r; ++c) out[r] += L[r][c] * z[c];
  return out;
}

void graph_section(const std::vector<perception::Landmark>& landmarks, unsigned seed) {
  std::printf(
      "\n== graph: a chain of N base nodes wandering by the stock table, odometry 3 %% long and 0.03 deg a step\n"
      "   off, its landmarks seen every 5th node with the noise the localizer assumes (synthetic). batch: one\n"
      "   estimate of the whole chain; incremental: an estimate after every look, as a robot does (the last one)\n");
  std::printf("%7s %12s %6s %6s %10s %12s %6s %10s %9s\n", "nodes", "", "batch", "", "", "incremental", "", "",
              "analyses");
  std::printf("%7s %12s %6s %6s %10s %12s %6s %10s %9s\n", "", "solve ms", "iters", "fact.", "error mm", "solve ms",
              "iters", "error mm", "");
  const Transform camera(SimTK::Rotation(35 * kDeg, SimTK::YAxis), Vec3(-0.12, 0.18, 1.28));
  for (int n : {10, 100, 1000, 10000}) {
    const bool incremental = n <= 1000;
    std::mt19937 rng(seed);
    perception::Localizer batch(landmarks), live(landmarks);
    PlanarPose truth{1.5, 1.0, 0}, believed = truth;
    std::optional<perception::BaseEstimate> last;
    PlanarPose truth_at_last = truth;
    for (int i = 0; i < n; ++i) {
      // Small steps back and forth about the stock table's waypoint; the odometry drifts.
      const PlanarPose step{0.02 * std::sin(0.1 * i), 0.02 * std::cos(0.07 * i), 0.01 * std::sin(0.05 * i)};
      truth = perception::compose(truth, step);
      believed = perception::compose(believed, {step.x_m * 1.03, step.y_m * 1.03, step.yaw_rad + 0.0005});
      for (perception::Localizer* l : {&batch, &live}) l->add_odometry(believed, std::hypot(step.x_m, step.y_m));
      if (i % 5 != 0) continue;
      for (int k : {0, 1}) {
        const perception::Landmark& l = landmarks[k];
        Transform seen = ~pose3(truth) * l.pose_ground_tag;
        const perception::SightingNoise noise = perception::sighting_noise(camera, seen, l.size_m, {});
        seen.updP() += sample(noise, rng);
        batch.add_sighting(l.id, seen, noise);
        live.add_sighting(l.id, seen, noise);
      }
      if (incremental) last = live.estimate(), truth_at_last = truth;
    }
    const auto all = batch.estimate();
    if (!all) {
      std::printf("%7d  (no estimate)\n", n);
      continue;
    }
    std::printf("%7d %12.2f %6d %6d %10.2f", n, all->solve_ms, all->iterations, all->factorizations,
                position_error(all->pose_ground_base, truth) * 1000);
    if (incremental && last)
      std::printf(" %12.2f %6d %10.2f %9d\n", last->solve_ms, last->iterations,
                  position_error(last->pose_ground_base, truth_at_last) * 1000, last->analyses);
    else
      std::printf(" %12s %6s %10s %9d\n", "-", "-", "-", all->analyses);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int trials = 10, laps = 2;
  unsigned seed = 1;
  for (int i = 1; i < argc; ++i) {
    auto value = [&](const char* flag) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", flag);
        std::exit(2);
      }
      return std::atoi(argv[++i]);
    };
    if (!std::strcmp(argv[i], "--trials"))
      trials = std::max(1, value("--trials"));
    else if (!std::strcmp(argv[i], "--laps"))
      laps = std::max(1, value("--laps"));
    else if (!std::strcmp(argv[i], "--seed"))
      seed = static_cast<unsigned>(value("--seed"));
    else {
      std::fprintf(stderr, "usage: localization_bench [--trials N] [--laps N] [--seed N]\n");
      return 2;
    }
  }
  Eyes eyes(fixture::default_world());
  drift_section(eyes, trials, seed);
  tour_section(eyes, laps, seed);
  graph_section(eyes.landmarks, seed);
  return 0;
}
