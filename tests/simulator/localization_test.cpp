// Localization: the tables' landmarks, the odometry drift model and the pose graph, on synthetic
// sightings and on rendered frames of the stock table seen from a drifted base.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include <opencv2/imgcodecs.hpp>

#include "reasoner/knowledge/store.h"
#include "simulator/model/kinematics.h"
#include "simulator/perception/camera.h"
#include "simulator/perception/landmarks.h"
#include "simulator/perception/localization.h"
#include "simulator/perception/odometry.h"
#include "simulator/perception/tags.h"
#include "simulator/world/scene.h"
#include "tests/simulator/store_fixture.h"

namespace restock::simulator {
namespace {

using perception::Landmark;
using perception::Localizer;
using perception::PlanarPose;
using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

const double kDeg = SimTK::Pi / 180;

using fixture::default_world;
using fixture::pose3;

double position_error(const PlanarPose& a, const PlanarPose& b) { return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m); }
double yaw_error(const PlanarPose& a, const PlanarPose& b) {
  return std::abs(perception::wrap_angle(a.yaw_rad - b.yaw_rad));
}

// ---------------------------------------------------------------------------------------------
// Landmarks

TEST(Landmarks, TwoPerTableBehindTheSlotsFacingTheWaypoint) {
  const knowledge::World world = default_world();
  const auto landmarks = perception::table_landmarks(world);
  ASSERT_EQ(landmarks.size(), 2 * world.tables.size());
  std::set<int> ids;
  for (std::size_t k = 0; k < world.tables.size(); ++k) {
    const knowledge::Table& t = world.tables[k];
    const Landmark& left = landmarks[2 * k];
    const Landmark& right = landmarks[2 * k + 1];
    EXPECT_EQ(left.id, 586 - 2 * static_cast<int>(k));
    EXPECT_EQ(right.id, 585 - 2 * static_cast<int>(k));
    const Transform top = world::Scene::pose_ground_table_top(t);
    const knowledge::Waypoint& wp = *world.waypoint(t.waypoint);
    for (const Landmark* l : {&left, &right}) {
      ids.insert(l->id);
      EXPECT_EQ(l->table, t.name);
      EXPECT_DOUBLE_EQ(l->size_m, world.geometry.tag_size_m);
      EXPECT_EQ(l->name(), t.name + "_landmark_" + std::to_string(l->id));
      const Vec3 p_top = ~top * l->pose_ground_tag.p();
      // On the far edge behind the last row of slots (rules/slots.dl's grid), the board standing
      // on the top surface within the table's width, the tag's image above the products' height.
      const knowledge::Geometry& g = world.geometry;
      const double pitch = g.product_size_m + g.slot_gap_m;
      const int rows = static_cast<int>((t.depth_m + g.slot_gap_m) / pitch + 0.0001);
      const double slots_far_edge = (rows * pitch - pitch + g.product_size_m) / 2;
      EXPECT_GT(p_top[0], slots_far_edge + 0.01) << l->id;
      EXPECT_LE(p_top[0] + perception::kLandmarkBoardThicknessM, t.depth_m / 2 + 1e-12) << l->id;
      EXPECT_NEAR(p_top[2] + l->board_min_m[1], 0, 1e-12) << l->id;
      EXPECT_GT(p_top[2] - 10.0 / 16.0 * l->size_m, g.product_size_m) << l->id;
      EXPECT_LT(std::abs(p_top[1]) + l->board_max_m[0], t.width_m / 2) << l->id;
      // Upright, its normal level and towards the waypoint, its image's up the ground's.
      const Vec3 normal = l->pose_ground_tag.R() * Vec3(0, 0, 1), up = l->pose_ground_tag.R() * Vec3(0, 1, 0);
      EXPECT_NEAR(normal[2], 0, 1e-12);
      EXPECT_NEAR(up[2], 1, 1e-12);
      const Vec3 to_waypoint = Vec3(wp.x_m, wp.y_m, 0) - Vec3(l->pose_ground_tag.p()[0], l->pose_ground_tag.p()[1], 0);
      EXPECT_GT(SimTK::dot(normal, to_waypoint / to_waypoint.norm()), 0.8) << l->id;
      EXPECT_NEAR(SimTK::dot(normal, top.R() * Vec3(-1, 0, 0)), 1, 1e-12) << l->id;
    }
    // Left as the robot sees it: the top's +y.
    EXPECT_GT((~top * left.pose_ground_tag.p())[1], 0);
    EXPECT_LT((~top * right.pose_ground_tag.p())[1], 0);
  }
  EXPECT_EQ(ids.size(), landmarks.size());
  EXPECT_EQ(perception::find_landmark(landmarks, 586), &landmarks[0]);
  EXPECT_EQ(perception::find_landmark(landmarks, 8), nullptr);
  const Vec3 centre = *perception::landmarks_centre(landmarks, "stock_table");
  EXPECT_LT((centre - (landmarks[0].pose_ground_tag.p() + landmarks[1].pose_ground_tag.p()) / 2).norm(), 1e-12);
  EXPECT_FALSE(perception::landmarks_centre(landmarks, "no_such_table"));
}

TEST(Landmarks, DetectorOptionsCarryThemAndMarkTheirIdsAsNoProduct) {
  const knowledge::World world = default_world();
  const perception::DetectorOptions options = perception::detector_options(world);
  EXPECT_EQ(options.landmarks.size(), 2 * world.tables.size());
  // A product list that names an id a landmark has: the detection is still the landmark's.
  perception::Detection d;
  d.id = 586;
  d.landmark = true;
  perception::Detection product;
  product.id = 8;
  product.tag = "april_tag_cube_8";
  const auto seen = perception::products_seen({d, product});
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].id, 8);
}

// ---------------------------------------------------------------------------------------------
// Odometry drift

TEST(Odometry, WithoutDriftTheTruthIsTheBelief) {
  perception::Odometry odometry({0, 0, 0});
  const PlanarPose goal{1.5, 1.0, 0.7};
  const PlanarPose truth = odometry.drive(goal);
  EXPECT_NEAR(position_error(truth, goal), 0, 1e-12);
  EXPECT_NEAR(yaw_error(truth, goal), 0, 1e-12);
  EXPECT_NEAR(odometry.travelled_m(), std::hypot(1.5, 1.0), 1e-12);
}

TEST(Odometry, ScaleErrorHeadingDriftAndSeededNoise) {
  perception::OdometryDrift drift;
  drift.scale_error = 0.1;
  perception::Odometry scaled({0, 0, 0}, drift);
  PlanarPose truth = scaled.drive({1, 0, 0});
  EXPECT_NEAR(truth.x_m, 1.1, 1e-9);
  EXPECT_NEAR(truth.y_m, 0, 1e-9);
  EXPECT_DOUBLE_EQ(scaled.believed().x_m, 1);

  drift = {};
  drift.heading_drift_rad_per_m = 0.02;
  perception::Odometry drifting({0, 0, 0}, drift);
  truth = drifting.drive({2, 0, 0});
  EXPECT_NEAR(truth.yaw_rad, 0.04, 1e-9);
  // The heading turns on the way: the base ends left of its line, about d^2 / 2 * rate.
  EXPECT_NEAR(truth.y_m, 0.04, 0.003);

  drift = {};
  drift.turn_scale_error = -0.05;
  perception::Odometry turning({0, 0, 0}, drift);
  EXPECT_NEAR(turning.drive({0, 0, 1.0}).yaw_rad, 0.95, 1e-9);

  drift = {};
  drift.noise_m_per_sqrt_m = 0.01;
  drift.noise_rad_per_sqrt_m = 0.01;
  drift.seed = 3;
  perception::Odometry a({0, 0, 0}, drift), b({0, 0, 0}, drift);
  const PlanarPose ta = a.drive({1, 1, 0.5}), tb = b.drive({1, 1, 0.5});
  EXPECT_EQ(ta.x_m, tb.x_m);
  EXPECT_EQ(ta.yaw_rad, tb.yaw_rad);
  EXPECT_GT(position_error(ta, {1, 1, 0.5}), 0);
  drift.seed = 4;
  perception::Odometry c({0, 0, 0}, drift);
  EXPECT_NE(c.drive({1, 1, 0.5}).x_m, ta.x_m);

  // A correction moves the belief only.
  a.correct(ta);
  EXPECT_EQ(a.believed().x_m, ta.x_m);
  EXPECT_EQ(a.truth().x_m, ta.x_m);
}

TEST(Odometry, PlanarPoseAlgebra) {
  const PlanarPose a{1, 2, 0.5}, b{-0.3, 0.7, -2.0};
  const PlanarPose ab = perception::compose(a, b);
  const PlanarPose back = perception::between(a, ab);
  EXPECT_NEAR(position_error(back, b), 0, 1e-12);
  EXPECT_NEAR(yaw_error(back, b), 0, 1e-12);
  const Transform X = pose3(a) * pose3(b);
  EXPECT_NEAR(X.p()[0], ab.x_m, 1e-12);
  EXPECT_NEAR(X.p()[1], ab.y_m, 1e-12);
  EXPECT_NEAR(perception::wrap_angle(3 * SimTK::Pi), -SimTK::Pi, 1e-12);
  EXPECT_NEAR(perception::wrap_angle(-0.25), -0.25, 1e-15);
}

// ---------------------------------------------------------------------------------------------
// The pose graph on synthetic sightings

/// A camera_link in base_link as the shipped robot's head has it, looking ahead and down.
Transform camera_in_base() {
  return Transform(Rotation(SimTK::BodyRotationSequence, 0, SimTK::XAxis, 40 * kDeg, SimTK::YAxis, 0, SimTK::ZAxis),
                   Vec3(-0.12, 0.18, 1.28));
}

/// What the camera on a base at `truth` measures of a landmark: its pose in base_link.
Transform seen_from(const PlanarPose& truth, const Landmark& l) { return ~pose3(truth) * l.pose_ground_tag; }

TEST(Localizer, SyntheticGraphRecoversTheTruePoseExactly) {
  const knowledge::World world = default_world();
  const auto landmarks = perception::table_landmarks(world);
  Localizer localizer(landmarks);
  // The base truly at the stock table's waypoint after starting at wp0; the odometry believes
  // it is 4 cm and 3 degrees off.
  const PlanarPose start{0, 0, 0}, truth{1.5, 1.0, 0}, believed{1.53, 0.975, 3 * kDeg};
  localizer.add_odometry(start);
  EXPECT_FALSE(localizer.estimate()) << "odometry alone: nothing to localize by";
  localizer.add_odometry(believed);
  const Transform camera = camera_in_base();
  for (int id : {586, 585}) {
    const Landmark& l = *perception::find_landmark(landmarks, id);
    const Transform seen = seen_from(truth, l);
    ASSERT_TRUE(localizer.add_sighting(id, seen, perception::sighting_noise(camera, seen, l.size_m, {})));
  }
  auto estimate = localizer.estimate();
  ASSERT_TRUE(estimate);
  EXPECT_LT(position_error(estimate->pose_ground_base, truth), 1e-5);
  EXPECT_LT(yaw_error(estimate->pose_ground_base, truth), 1e-5);
  EXPECT_EQ(estimate->base_nodes, 2);
  EXPECT_EQ(estimate->landmark_sightings, 2);
  EXPECT_EQ(estimate->analyses, 1);
  EXPECT_GE(estimate->factorizations, 2);
  // The odometry's frame: a reading maps to the ground through it.
  const PlanarPose mapped = perception::compose(estimate->pose_ground_odometry, believed);
  EXPECT_LT(position_error(mapped, truth), 1e-5);
  // The covariance: symmetric, positive, millimetres and a fraction of a degree.
  const SimTK::Mat33& P = estimate->covariance;
  for (int r = 0; r < 3; ++r) {
    EXPECT_GT(P(r, r), 0);
    for (int c = 0; c < 3; ++c) EXPECT_DOUBLE_EQ(P(r, c), P(c, r));
  }
  EXPECT_LT(std::sqrt(P(0, 0) + P(1, 1)), 0.01);
  EXPECT_LT(std::sqrt(P(2, 2)), 0.5 * kDeg);
  // Again without changes: same structure, no new analysis.
  auto again = localizer.estimate();
  ASSERT_TRUE(again);
  EXPECT_EQ(again->analyses, 1);
  EXPECT_LT(position_error(again->pose_ground_base, truth), 1e-5);
}

TEST(Localizer, OneLandmarkFixesThePoseAndMoreSightingsShrinkTheCovariance) {
  const knowledge::World world = default_world();
  const auto landmarks = perception::table_landmarks(world);
  const PlanarPose truth{1.5, 1.0, 0}, believed{1.47, 1.02, -2 * kDeg};
  const Transform camera = camera_in_base();
  std::vector<double> sigmas;
  for (int count : {1, 2}) {
    Localizer localizer(landmarks);
    localizer.add_odometry(believed);
    for (int id : {586, 585}) {
      if (id == 585 && count < 2) continue;
      const Landmark& l = *perception::find_landmark(landmarks, id);
      const Transform seen = seen_from(truth, l);
      localizer.add_sighting(id, seen, perception::sighting_noise(camera, seen, l.size_m, {}));
    }
    auto estimate = localizer.estimate();
    ASSERT_TRUE(estimate) << count;
    EXPECT_LT(position_error(estimate->pose_ground_base, truth), 1e-5) << count;
    EXPECT_LT(yaw_error(estimate->pose_ground_base, truth), 1e-5) << count;
    sigmas.push_back(std::sqrt(estimate->covariance(2, 2)));
  }
  EXPECT_LT(sigmas[1], 0.5 * sigmas[0]) << "two landmarks 0.6 m apart pin the yaw far better than one's own tilt";
}

TEST(Localizer, UnknownTagsBecomeNodesAndLandmarksCarryThePoseAcrossMoves) {
  const knowledge::World world = default_world();
  const auto landmarks = perception::table_landmarks(world);
  perception::LocalizerOptions options;
  options.unknown_tags = true;
  Localizer localizer(landmarks, options);
  const Transform camera = camera_in_base();
  // Three looks: at the stock table, a step aside (seeing a product only), and at the
  // refrigerator table. The odometry drifts 2 % and a degree per metre.
  perception::OdometryDrift drift;
  drift.scale_error = 0.02;
  drift.heading_drift_rad_per_m = 1 * kDeg;
  const PlanarPose wp1{1.5, 1.0, 0}, aside{1.5, 0.6, 0}, wp2{1.5, -1.0, 0};
  perception::Odometry odometry(wp1, drift);
  const Transform product = Transform(Rotation(0.3, SimTK::ZAxis), Vec3(2.1, 0.8, 0.75));
  auto sight = [&](const PlanarPose& truth, int id, const Transform& pose_ground_tag) {
    const Transform seen = ~pose3(truth) * pose_ground_tag;
    return localizer.add_sighting(id, seen, perception::sighting_noise(camera, seen, 0.045, options));
  };
  localizer.add_odometry(odometry.believed());
  for (int id : {586, 585}) ASSERT_TRUE(sight(wp1, id, perception::find_landmark(landmarks, id)->pose_ground_tag));
  ASSERT_TRUE(sight(wp1, 42, product));
  PlanarPose truth = odometry.drive(aside);
  localizer.add_odometry(odometry.believed(), 0.4);
  ASSERT_TRUE(sight(truth, 42, product));
  truth = odometry.drive(wp2);
  EXPECT_GT(position_error(truth, wp2), 0.02) << "the drift is to be corrected";
  localizer.add_odometry(odometry.believed(), 1.6);
  for (int id : {584, 583}) ASSERT_TRUE(sight(truth, id, perception::find_landmark(landmarks, id)->pose_ground_tag));
  auto estimate = localizer.estimate();
  ASSERT_TRUE(estimate);
  EXPECT_EQ(estimate->base_nodes, 3);
  EXPECT_EQ(estimate->tag_sightings, 2);
  // The sightings are exact, the odometry is not (it drifted, as the test wants): its factors,
  // centimetres loose, pull the poses by a fraction of a millimetre.
  EXPECT_LT(position_error(estimate->pose_ground_base, truth), 1e-3);
  EXPECT_LT(yaw_error(estimate->pose_ground_base, truth), 0.05 * kDeg);
  const auto tag = localizer.tag_pose(42);
  ASSERT_TRUE(tag);
  EXPECT_LT(std::hypot(tag->x_m - 2.1, tag->y_m - 0.8), 1e-3);
  EXPECT_LT(std::abs(perception::wrap_angle(tag->yaw_rad - perception::planar_yaw(product.R()))), 0.2 * kDeg);
  EXPECT_FALSE(localizer.tag_pose(43));
}

TEST(Localizer, BadInputGivesNoEstimateAndNoCrash) {
  const knowledge::World world = default_world();
  const auto landmarks = perception::table_landmarks(world);
  Localizer empty(landmarks);
  EXPECT_FALSE(empty.estimate()) << "no node";
  perception::Detection d;
  d.id = 586;
  d.landmark = true;
  d.pose_camera_tag = Transform(Vec3(0, 0, 0.8));
  EXPECT_FALSE(empty.add_sighting(d, camera_in_base())) << "no base node to see it from";
  empty.add_odometry({1.5, 1.0, 0});
  EXPECT_FALSE(empty.estimate()) << "no sighting";
  d.id = 8;  // a product, and unknown tags are off
  EXPECT_FALSE(empty.add_sighting(d, camera_in_base()));
  d.id = 586;
  d.pose_camera_tag = Transform(Vec3(std::nan(""), 0, 0.8));
  EXPECT_FALSE(empty.add_sighting(d, camera_in_base()));
  perception::SightingNoise zero;  // a covariance of zero is no measurement
  EXPECT_FALSE(empty.add_sighting(586, Transform(), zero));
  EXPECT_FALSE(empty.estimate());
  EXPECT_EQ(empty.landmark_sightings(), 0);
  Localizer none({});
  none.add_odometry({0, 0, 0});
  EXPECT_FALSE(none.add_sighting(d, camera_in_base())) << "no landmarks at all";
  EXPECT_FALSE(none.estimate());
}

TEST(Localizer, AnOutlierSightingIsDownWeighted) {
  const knowledge::World world = default_world();
  const auto landmarks = perception::table_landmarks(world);
  const PlanarPose truth{1.5, 1.0, 0};
  const Transform camera = camera_in_base();
  Localizer localizer(landmarks);
  localizer.add_odometry({1.52, 1.01, kDeg});
  for (int look = 0; look < 3; ++look)
    for (int id : {586, 585}) {
      const Landmark& l = *perception::find_landmark(landmarks, id);
      Transform seen = seen_from(truth, l);
      if (look == 0 && id == 586) seen.updP() += Vec3(0.05, -0.05, 0);  // 7 cm off: a bad pose
      localizer.add_sighting(id, seen, perception::sighting_noise(camera, seen, l.size_m, {}));
    }
  auto estimate = localizer.estimate();
  ASSERT_TRUE(estimate);
  EXPECT_LT(position_error(estimate->pose_ground_base, truth), 0.005);
}

// ---------------------------------------------------------------------------------------------
// Rendered: the head camera at the stock table, the base drifted

/// The robot at the stock table's waypoint, three deliveries on the table's second row.
struct AtStockTable : fixture::RobotAtTable {
  AtStockTable() : AtStockTable(default_world()) {}
  explicit AtStockTable(knowledge::World w)
      : RobotAtTable(w,
                     {{"april_tag_cube_15", 1.0, fixture::on_table(w, "stock_table", -0.05, -0.35)},
                      {"april_tag_cube_23", 0.1, fixture::on_table(w, "stock_table", -0.05, -0.25)},
                      {"april_tag_cube_8", 0.5, fixture::on_table(w, "stock_table", -0.05, -0.05)}},
                     "stock_table") {}
};

/// Largest distance (px) of a landmark detection's corners from the projection of its true ones.
double landmark_corner_error(const perception::CameraInfo& camera, const Transform& pose_ground_camera,
                             const Landmark& l, const perception::Detection& d) {
  const Transform G_opt = pose_ground_camera * Transform(perception::rotation_link_optical());
  const double s = l.size_m / 2;
  const Vec3 corners[4] = {Vec3(-s, -s, 0), Vec3(s, -s, 0), Vec3(s, s, 0), Vec3(-s, s, 0)};  // apriltag's order
  double worst = 0;
  for (int k = 0; k < 4; ++k) {
    const Vec3 c = ~G_opt * (l.pose_ground_tag * corners[k]);
    const double u = camera.K(0, 0) * c[0] / c[2] + camera.K(0, 2), v = camera.K(1, 1) * c[1] / c[2] + camera.K(1, 2);
    worst = std::max(worst, std::hypot(d.corners[k].x - u, d.corners[k].y - v));
  }
  return worst;
}

TEST(Localization, RenderedLandmarksBringADriftedBaseBackWithinACentimetre) {
  AtStockTable s;
  const perception::CameraInfo camera = fixture::head_camera();
  reasoner::Diagnostics diag;
  auto renderer = perception::Renderer::create(camera, diag);
  ASSERT_TRUE(renderer) << diag.format_all();
  perception::TagDetector detector(camera, perception::detector_options(s.world));
  const auto landmarks = perception::table_landmarks(s.world);
  // At the stock table from four drifted poses (one not drifted), then at each other table
  // (their waypoints face the other way for two of them).
  struct Case {
    std::string table;
    PlanarPose drift;  // in the waypoint's frame
  };
  const std::vector<Case> cases = {{"stock_table", {0.03, -0.02, 2 * kDeg}},
                                   {"stock_table", {-0.03, 0.03, -3 * kDeg}},
                                   {"stock_table", {0.02, 0.04, 1 * kDeg}},
                                   {"stock_table", {0, 0, 0}},
                                   {"refrigerator_table", {-0.04, -0.02, 2.5 * kDeg}},
                                   {"bin_table", {0.02, 0.03, -2 * kDeg}},
                                   {"shelf_table", {0.05, 0, 1.5 * kDeg}}};
  for (const Case& c : cases) {
    const knowledge::Table& table = *s.world.table(c.table);
    const knowledge::Waypoint& wp = *s.world.waypoint(table.waypoint);
    const PlanarPose believed{wp.x_m, wp.y_m, wp.yaw_rad};  // where the odometry says the base is
    const PlanarPose truth = perception::compose(believed, c.drift);
    const Vec3 centre = *perception::landmarks_centre(landmarks, c.table);
    const int k = static_cast<int>(&table - s.world.tables.data());
    s.place_base(truth);
    // The robot aims its head where it believes the landmarks are: from the true base that is
    // a little off, as it would be.
    const auto [X, reachable] = s.aim_at(pose3(truth) * (~pose3(believed) * centre));
    EXPECT_TRUE(reachable);
    const cv::Mat image = renderer->render(*s.scene, s.state, X);
    // The detector is told the camera pose the robot believes.
    const Transform believed_camera = pose3(believed) * *perception::pose_base_camera(*s.scene, s.state, *s.robot);
    const auto detections = detector.detect(image, believed_camera);
    if (std::getenv("RESTOCK_KEEP_IMAGES"))
      cv::imwrite(::testing::TempDir() + "restock_localization.png",
                  perception::draw_detections(image, detections, camera, s.world.geometry.tag_size_m));

    Localizer localizer(perception::table_landmarks(s.world));
    localizer.add_odometry(believed);
    const Transform camera_in_base = *perception::pose_base_camera(*s.scene, s.state, *s.robot);
    std::set<int> landmark_ids;
    for (const auto& d : detections) {
      if (!d.landmark) continue;
      landmark_ids.insert(d.id);
      EXPECT_EQ(d.tag, c.table + "_landmark_" + std::to_string(d.id));
      const Landmark* l = perception::find_landmark(localizer.landmarks(), d.id);
      ASSERT_TRUE(l);
      EXPECT_LT(landmark_corner_error(camera, X, *l, d), 1.0) << d.id;
      const Transform truth_in_base = ~pose3(truth) * l->pose_ground_tag;
      const Transform seen_in_base =
          camera_in_base * Transform(perception::rotation_link_optical()) * d.pose_camera_tag;
      std::printf("  landmark %d: %.2f m, incidence %2.0f deg, position error in base %.1f mm\n", d.id, d.distance_m,
                  d.incidence_rad / kDeg, (seen_in_base.p() - truth_in_base.p()).norm() * 1000);
      EXPECT_TRUE(localizer.add_sighting(d, camera_in_base));
    }
    EXPECT_EQ(landmark_ids, (std::set<int>{585 - 2 * k, 586 - 2 * k})) << "both of the table's landmarks in view";
    // The products are the products, no landmark among them.
    std::vector<std::string> products;
    for (const auto& p : perception::products_seen(detections)) products.push_back(p.tag);
    std::sort(products.begin(), products.end());
    const std::vector<std::string> on_table = {"april_tag_cube_15", "april_tag_cube_23", "april_tag_cube_8"};
    EXPECT_EQ(products, c.table == "stock_table" ? on_table : std::vector<std::string>{}) << c.table;

    const auto estimate = localizer.estimate();
    ASSERT_TRUE(estimate);
    const double before = position_error(believed, truth), after = position_error(estimate->pose_ground_base, truth);
    const double yaw_after = yaw_error(estimate->pose_ground_base, truth);
    std::printf(
        "%-18s drifted %.1f mm, %.1f deg -> localized %.2f mm, %.3f deg (sigma %.2f mm, %.3f deg; %d "
        "iterations, %.3f ms)\n",
        c.table.c_str(), before * 1000, yaw_error(believed, truth) / kDeg, after * 1000, yaw_after / kDeg,
        std::sqrt(estimate->covariance(0, 0) + estimate->covariance(1, 1)) * 1000,
        std::sqrt(estimate->covariance(2, 2)) / kDeg, estimate->iterations, estimate->solve_ms);
    EXPECT_LT(after, 0.01);
    EXPECT_LT(yaw_after, 0.5 * kDeg);
  }
}

TEST(Localization, AfterADriftingDriveANoisyBlurredLookLocalizesAndTheBeliefIsCorrected) {
  AtStockTable s;
  const perception::CameraInfo camera = fixture::head_camera();
  perception::RenderOptions render;
  render.blur_sigma_px = 0.7;
  render.noise_sigma = 3;
  reasoner::Diagnostics diag;
  auto renderer = perception::Renderer::create(camera, diag, render);
  ASSERT_TRUE(renderer) << diag.format_all();
  perception::TagDetector detector(camera, perception::detector_options(s.world));
  Localizer localizer(perception::table_landmarks(s.world));
  // From wp0 to the stock table's waypoint (1.8 m): 3 % long, 1.5 degrees of heading per metre.
  perception::OdometryDrift drift;
  drift.scale_error = 0.03;
  drift.heading_drift_rad_per_m = 1.5 * kDeg;
  drift.noise_m_per_sqrt_m = 0.003;
  drift.seed = 11;
  const knowledge::Waypoint& wp0 = *s.world.waypoint("wp0");
  const knowledge::Waypoint& wp1 = *s.world.waypoint("wp_table_1");
  perception::Odometry odometry({wp0.x_m, wp0.y_m, wp0.yaw_rad}, drift);
  localizer.add_odometry(odometry.believed());
  const PlanarPose truth = odometry.drive({wp1.x_m, wp1.y_m, wp1.yaw_rad});
  localizer.add_odometry(odometry.believed(), odometry.travelled_m());
  const double drifted = position_error(odometry.believed(), truth);
  EXPECT_GT(drifted, 0.03);
  s.place_base(truth);
  const Vec3 centre = *perception::landmarks_centre(localizer.landmarks(), "stock_table");
  const auto [X, reachable] = s.aim_at(pose3(truth) * (~pose3(odometry.believed()) * centre));
  EXPECT_TRUE(reachable);
  const cv::Mat image = renderer->render(*s.scene, s.state, X);
  const auto detections =
      detector.detect(image, pose3(odometry.believed()) * *perception::pose_base_camera(*s.scene, s.state, *s.robot));
  EXPECT_EQ(localizer.add_sightings(detections, *perception::pose_base_camera(*s.scene, s.state, *s.robot)), 2)
      << "the two landmarks, not the three products";
  const auto estimate = localizer.estimate();
  ASSERT_TRUE(estimate);
  std::printf("drive 1.8 m: drifted %.1f mm, %.2f deg -> localized %.2f mm, %.3f deg\n", drifted * 1000,
              yaw_error(odometry.believed(), truth) / kDeg, position_error(estimate->pose_ground_base, truth) * 1000,
              yaw_error(estimate->pose_ground_base, truth) / kDeg);
  EXPECT_LT(position_error(estimate->pose_ground_base, truth), 0.01);
  EXPECT_LT(yaw_error(estimate->pose_ground_base, truth), 0.5 * kDeg);
  // The robot takes the estimate as its belief; its next move starts from there.
  odometry.correct(estimate->pose_ground_base);
  EXPECT_LT(position_error(odometry.believed(), odometry.truth()), 0.01);
}

}  // namespace
}  // namespace restock::simulator
