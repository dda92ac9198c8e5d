// Perception: camera_info files, the OSMesa camera and AprilTag detection, checked against the
// scene's true poses: the head camera at the stock table's waypoint, overhead views at several
// heights, lens distortion, noise and blur, a product out of view, bad camera_info files.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "reasoner/knowledge/store.h"
#include "simulator/model/kinematics.h"
#include "simulator/perception/camera.h"
#include "simulator/perception/tags.h"
#include "simulator/world/scene.h"
#include "tests/simulator/store_fixture.h"

namespace restock::simulator {
namespace {

namespace fs = std::filesystem;
using perception::CameraInfo;
using perception::Detection;
using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

using fixture::default_world;
using fixture::head_camera;

/// Process CPU time (ms): the machine's load does not count; llvmpipe's threads do.
double cpu_ms() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

/// The default store's four deliveries on the stock table, in tag order along the first row of
/// slots, where rules/slots.dl puts deliveries (x -0.15 in the top's frame, y -0.35 .. -0.05:
/// the row nearest the robot, seen some 45 degrees below the horizontal, which the head's pan
/// stage must not hide), one turned, and a fifth product on the refrigerator table, out of the
/// stock table's view. The robot stands at the stock table's waypoint with its arm stowed
/// (model::arm_stow_q), out of the head camera's view (the home pose's forearm and gripper hide
/// the right half of the table).
struct Store : fixture::RobotAtTable {
  Store() : Store(default_world()) {}
  explicit Store(knowledge::World w)
      : RobotAtTable(w,
                     {{"april_tag_cube_15", 1.0, fixture::on_table(w, "stock_table", -0.15, -0.35)},
                      {"april_tag_cube_23", 0.1, fixture::on_table(w, "stock_table", -0.15, -0.25)},
                      {"april_tag_cube_24", 0.5, fixture::on_table(w, "stock_table", -0.15, -0.15, 0.3)},
                      {"april_tag_cube_8", 0.5, fixture::on_table(w, "stock_table", -0.15, -0.05)},
                      {"april_tag_cube_42", 0.5, fixture::on_table(w, "refrigerator_table", 0, 0)}},
                     "stock_table") {}
  Transform truth(const std::string& tag) const { return scene->pose_ground_product(state, *scene->product(tag)); }
  Vec3 table_point(double x, double y) const {
    return world::Scene::pose_ground_table_top(*world.table("stock_table")) * Vec3(x, y, 0);
  }
  /// Points the head at a ground point; returns the camera's pose.
  Transform aim(const Vec3& target) {
    auto [X, reachable] = aim_at(target);
    EXPECT_TRUE(reachable);
    return X;
  }
};

/// Largest distance (px) of a detection's corners from the projection of the true corners of
/// the tag on the product's best matching face.
double corner_error(const Store& store, const CameraInfo& camera, const Transform& pose_ground_camera,
                    const Detection& d) {
  const Transform G_opt = pose_ground_camera * Transform(perception::rotation_link_optical());
  const double s = store.world.geometry.tag_size_m / 2;
  double best = 1e9;
  for (auto f : perception::kTaggedFaces) {
    const Transform F = store.truth(d.tag) * perception::pose_product_face(f, store.world.geometry.product_size_m);
    const Vec3 corners[4] = {Vec3(-s, -s, 0), Vec3(s, -s, 0), Vec3(s, s, 0), Vec3(-s, s, 0)};  // apriltag's order
    double worst = 0;
    for (int k = 0; k < 4; ++k) {
      const Vec3 c = ~G_opt * (F * corners[k]);
      const double u = camera.K(0, 0) * c[0] / c[2] + camera.K(0, 2), v = camera.K(1, 1) * c[1] / c[2] + camera.K(1, 2);
      worst = std::max(worst, std::hypot(d.corners[k].x - u, d.corners[k].y - v));
    }
    best = std::min(best, worst);
  }
  return best;
}

/// Checks each product seen against its true pose: within `tolerance_m`, yaw within 3 degrees
/// (modulo the cube's quarter turns); returns the largest error.
double check_sightings(const Store& store, const std::vector<perception::ProductSighting>& seen, double tolerance_m,
                       const char* what) {
  double worst = 0;
  for (const auto& s : seen) {
    const world::SceneProduct* p = store.scene->product(s.tag);
    EXPECT_TRUE(p) << what << ": tag " << s.id << " named '" << s.tag << "' is no product";
    if (!p) continue;
    EXPECT_EQ(perception::TagMap().id(s.tag), s.id);
    const Transform truth = store.truth(s.tag);
    const double error = (s.pose_ground_product.p() - truth.p()).norm();
    const Vec3 x_seen = s.pose_ground_product.R() * Vec3(1, 0, 0), x_true = truth.R() * Vec3(1, 0, 0);
    double yaw = std::atan2(x_seen[1], x_seen[0]) - std::atan2(x_true[1], x_true[0]);
    yaw = std::remainder(yaw, SimTK::Pi / 2);
    std::printf("  %-18s %d tag(s), error %5.2f mm, yaw %+5.2f deg\n", s.tag.c_str(), s.detections, error * 1000,
                yaw * 180 / SimTK::Pi);
    EXPECT_LT(error, tolerance_m) << what << ": " << s.tag;
    EXPECT_LT(std::abs(yaw), 3 * SimTK::Pi / 180) << what << ": " << s.tag;
    worst = std::max(worst, error);
  }
  return worst;
}

std::vector<std::string> tags_of(const std::vector<perception::ProductSighting>& seen) {
  std::vector<std::string> out;
  for (const auto& s : seen) out.push_back(s.tag);
  std::sort(out.begin(), out.end());
  return out;
}

const std::vector<std::string> kStockTags = {"april_tag_cube_15", "april_tag_cube_23", "april_tag_cube_24",
                                             "april_tag_cube_8"};

TEST(Perception, HeadCameraAtTheStockTableSeesEveryDeliveryWithinACentimetre) {
  Store store;
  const CameraInfo camera = head_camera();
  reasoner::Diagnostics diag;
  auto renderer = perception::Renderer::create(camera, diag);
  ASSERT_TRUE(renderer) << diag.format_all();
  perception::TagDetector detector(camera, perception::detector_options(store.world));
  const Transform X = store.aim(store.table_point(-0.15, -0.2));

  double c0 = cpu_ms();
  cv::Mat image = renderer->render(*store.scene, store.state, X);
  const double first_ms = cpu_ms() - c0;
  double render_ms = 0, detect_ms = 0;
  std::vector<Detection> detections;
  const int frames = 5;
  for (int i = 0; i < frames; ++i) {
    c0 = cpu_ms();
    image = renderer->render(*store.scene, store.state, X);
    render_ms += (cpu_ms() - c0) / frames;
    c0 = cpu_ms();
    detections = detector.detect(image, X);
    detect_ms += (cpu_ms() - c0) / frames;
  }
  std::printf("head camera 640x480: first frame %.0f ms, then render %.2f ms, detect %.2f ms (CPU per frame)\n",
              first_ms, render_ms, detect_ms);
  ASSERT_EQ(image.cols, 640);
  ASSERT_EQ(image.rows, 480);
  ASSERT_EQ(image.type(), CV_8UC3);

  for (const auto& d : detections) {
    if (d.landmark) continue;  // the table's own tags (localization_test.cpp checks them)
    std::printf("  tag %2d %-6s margin %5.1f  %.2f m  incidence %2.0f deg  corners off by %.2f px\n", d.id,
                perception::face_name(d.face), d.decision_margin, d.distance_m, d.incidence_rad * 180 / SimTK::Pi,
                corner_error(store, camera, X, d));
    if (d.incidence_rad < SimTK::Pi / 4) {
      EXPECT_LT(corner_error(store, camera, X, d), 1.0) << d.tag;
    }
  }
  const auto seen = perception::products_seen(detections);
  EXPECT_EQ(tags_of(seen), kStockTags);  // not april_tag_cube_42, on the refrigerator table
  check_sightings(store, seen, 0.01, "head camera");

  // The frame, with the detections drawn, looks right (written, checked, removed).
  const fs::path png = fs::path(::testing::TempDir()) / ("restock_perception_" + std::to_string(::getpid()) + ".png");
  ASSERT_TRUE(cv::imwrite(png.string(),
                          perception::draw_detections(image, detections, camera, store.world.geometry.tag_size_m)));
  cv::Mat back = cv::imread(png.string());
  EXPECT_EQ(back.size(), image.size());
  if (!std::getenv("RESTOCK_KEEP_IMAGES")) fs::remove(png);
}

TEST(Perception, OverheadViewsFromHalfAMetreToOneAndAHalf) {
  Store store;
  const CameraInfo camera = head_camera();
  reasoner::Diagnostics diag;
  auto renderer = perception::Renderer::create(camera, diag);
  ASSERT_TRUE(renderer) << diag.format_all();
  perception::TagDetector detector(camera, perception::detector_options(store.world));
  const Vec3 centre = store.table_point(-0.15, -0.2) + Vec3(0, 0, store.world.geometry.product_size_m);
  // At 1.5 m a 45 mm tag is 16 pixels wide: too small for quads at decimate 1.5.
  perception::DetectorOptions full = perception::detector_options(store.world);
  full.decimate = 1;
  perception::TagDetector full_detector(camera, full);
  for (double height : {0.5, 1.0, 1.5}) {
    // Above the row and a little towards the waypoint, looking at its centre.
    const Transform X = perception::look_at(centre + Vec3(-0.3 * height, 0.1, height), centre);
    const cv::Mat image = renderer->render(*store.scene, store.state, X);
    const auto detections = (height > 1.2 ? full_detector : detector).detect(image, X);
    std::printf("overhead %.1f m%s:\n", height, height > 1.2 ? " (decimate 1)" : "");
    for (const auto& d : detections)
      if (!d.landmark && d.incidence_rad < SimTK::Pi / 4) {
        EXPECT_LT(corner_error(store, camera, X, d), 1.0) << d.tag;
      }
    const auto seen = perception::products_seen(detections);
    EXPECT_EQ(tags_of(seen), kStockTags) << height;
    check_sightings(store, seen, 0.01, "overhead");
  }
}

TEST(Perception, ProductOutOfViewIsNotDetected) {
  Store store;
  const CameraInfo camera = head_camera();
  reasoner::Diagnostics diag;
  auto renderer = perception::Renderer::create(camera, diag);
  ASSERT_TRUE(renderer) << diag.format_all();
  perception::TagDetector detector(camera, perception::detector_options(store.world));
  // Looking at the refrigerator table from beside the stock table: only its product.
  const auto* fridge = store.world.table("refrigerator_table");
  const Vec3 fridge_top(fridge->x_m, fridge->y_m, fridge->height_m);
  Transform X = perception::look_at(fridge_top + Vec3(-0.5, 0.4, 0.6), fridge_top);
  auto seen = perception::products_seen(detector.detect(renderer->render(*store.scene, store.state, X), X));
  EXPECT_EQ(tags_of(seen), std::vector<std::string>{"april_tag_cube_42"});
  check_sightings(store, seen, 0.01, "refrigerator table");
  // Turned away from both tables: nothing.
  X = perception::look_at(Vec3(1.5, 1.0, 1.2), Vec3(0.5, 1.0, 0.8));
  EXPECT_TRUE(detector.detect(renderer->render(*store.scene, store.state, X), X).empty());
  // Behind the camera: the stock table's products are behind it.
  X = perception::look_at(store.table_point(-0.6, -0.2) + Vec3(0, 0, 0.4), store.table_point(-1.5, -0.2));
  EXPECT_TRUE(detector.detect(renderer->render(*store.scene, store.state, X), X).empty());
}

TEST(Perception, NoiseAndBlurAreSeededAndTagsSurviveThem) {
  Store store;
  const CameraInfo camera = head_camera();
  perception::RenderOptions options;
  options.blur_sigma_px = 0.7;
  options.noise_sigma = 3;
  options.seed = 7;
  reasoner::Diagnostics diag;
  auto a = perception::Renderer::create(camera, diag, options), b = perception::Renderer::create(camera, diag, options);
  ASSERT_TRUE(a && b) << diag.format_all();
  const Transform X = store.aim(store.table_point(-0.15, -0.2));
  const cv::Mat image = a->render(*store.scene, store.state, X);
  EXPECT_EQ(cv::norm(image, b->render(*store.scene, store.state, X), cv::NORM_INF), 0) << "same seed, same image";
  EXPECT_GT(cv::norm(image, a->render(*store.scene, store.state, X), cv::NORM_INF), 0) << "fresh noise per frame";
  perception::TagDetector detector(camera, perception::detector_options(store.world));
  const auto seen = perception::products_seen(detector.detect(image, X));
  std::printf("blur 0.7 px, noise 3/255:\n");
  EXPECT_EQ(tags_of(seen), kStockTags);
  check_sightings(store, seen, 0.01, "noisy");
}

TEST(Perception, LensDistortionIsRenderedAndUndoneByTheDetector) {
  Store store;
  CameraInfo camera = head_camera();
  camera.distortion = {-0.25, 0.08, 0.001, -0.001, 0};
  reasoner::Diagnostics diag;
  auto distorted = perception::Renderer::create(camera, diag);
  auto pinhole = perception::Renderer::create(head_camera(), diag);
  ASSERT_TRUE(distorted && pinhole) << diag.format_all();
  const Transform X = store.aim(store.table_point(-0.15, -0.2));
  const cv::Mat image = distorted->render(*store.scene, store.state, X);
  EXPECT_GT(cv::norm(image, pinhole->render(*store.scene, store.state, X), cv::NORM_L1) / image.total(), 3.0);
  perception::TagDetector detector(camera, perception::detector_options(store.world));
  const auto seen = perception::products_seen(detector.detect(image, X));
  std::printf("barrel distortion k1 -0.25:\n");
  EXPECT_EQ(tags_of(seen), kStockTags);
  check_sightings(store, seen, 0.01, "distorted");
}

TEST(Perception, HeadAimPointsTheCameraAxisAtTheTarget) {
  Store store;
  for (Vec3 target : {store.table_point(0, 0), store.table_point(0.15, 0.35), Vec3(3, -1, 0.2)}) {
    const Transform X = store.aim(target);
    const Vec3 d = ~X.R() * (target - X.p());
    EXPECT_LT(std::hypot(d[1], d[2]) / d[0], 1e-3);
  }
  // Straight behind the robot is beyond the pan joint's limits.
  perception::HeadAim behind = perception::aim_head(*store.scene, store.state, *store.robot, Vec3(-1, 1, 1));
  EXPECT_FALSE(behind.reachable);
}

TEST(Perception, TagIdsFromTrailingNumbersUnlessMapped) {
  perception::TagMap tags;
  EXPECT_EQ(tags.id("april_tag_cube_8"), 8);
  EXPECT_EQ(tags.id("cube586"), 586);
  EXPECT_EQ(tags.id("cube587"), std::nullopt);  // tag36h11 has 587 codes
  EXPECT_EQ(tags.id("yoghurt"), std::nullopt);
  EXPECT_EQ(tags.name(23), "april_tag_cube_23");
  tags.set("yoghurt", 23);
  EXPECT_EQ(tags.id("yoghurt"), 23);
  EXPECT_EQ(tags.name(23), "yoghurt");
  EXPECT_EQ(tags.id("april_tag_cube_23"), std::nullopt);  // 23 belongs to the mapped name
  const perception::TagImage image = perception::tag36h11_image(8);
  ASSERT_EQ(image.cells, 10);
  EXPECT_EQ(image.border_cells, 8);
  EXPECT_EQ(image.pixels[0], 255);     // the white ring
  EXPECT_EQ(image.pixels[10 + 1], 0);  // the black border
  EXPECT_TRUE(perception::tag36h11_image(587).pixels.empty());
}

TEST(CameraInfo, ShippedHeadCameraLoads) {
  const CameraInfo info = head_camera();
  EXPECT_EQ(info.width, 640);
  EXPECT_EQ(info.height, 480);
  EXPECT_EQ(info.camera_name, "head_camera");
  EXPECT_DOUBLE_EQ(info.K(0, 0), 525);
  EXPECT_DOUBLE_EQ(info.K(0, 2), 320);
  EXPECT_DOUBLE_EQ(info.K(1, 2), 240);
  EXPECT_FALSE(info.has_distortion());
}

TEST(CameraInfo, BadFilesGiveLocatedErrors) {
  const std::string good =
      "image_width: 640\n"
      "image_height: 480\n"
      "camera_matrix:\n"
      "  rows: 3\n"
      "  cols: 3\n"
      "  data: [525, 0, 320, 0, 525, 240, 0, 0, 1]\n"
      "distortion_model: plumb_bob\n"
      "distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}\n";
  struct Case {
    std::string name, text, expected;
  };
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  const std::vector<Case> cases = {
      {"short_matrix", replace("0, 0, 1]", "0, 1]"),
       ":6:9: error: 'camera_matrix' data has 8 numbers, 3 x 3 = 9 expected"},
      {"not_a_number", replace("525, 0, 320", "525, zero, 320"),
       ":6:15: error: 'camera_matrix' data must be a finite number"},
      {"zero_width", replace("image_width: 640", "image_width: 0"),
       ":1:14: error: 'image_width' must be a whole number"},
      {"no_height", replace("image_height: 480\n", ""), ":1:1: error: camera_info has no 'image_height'"},
      {"rows", replace("rows: 3", "rows: 4"), ":4:9: error: 'camera_matrix' must have 3 rows, not 4"},
      {"model", replace("plumb_bob", "equidistant"), ":7:19: error: distortion model 'equidistant' is not supported"},
      {"syntax", replace("data: [525", "data: [[525"), "error: YAML syntax error"},
      {"negative_focal", replace("[525, 0", "[-525, 0"), ":6:9: error: camera_matrix must have positive focal lengths"},
      {"coefficients", replace("cols: 5, data: [0, 0, 0, 0, 0]", "cols: 3, data: [0, 0, 0]"),
       ":8:51: error: distortion_coefficients must have 0, 4, 5, 8, 12 or 14 numbers, not 3"},
  };
  for (const auto& c : cases) {
    const std::string path =
        ::testing::TempDir() + "restock_camera_" + std::to_string(::getpid()) + "_" + c.name + ".yaml";
    std::ofstream(path) << c.text;
    reasoner::Diagnostics diag;
    EXPECT_FALSE(perception::load_camera_info(path, diag)) << c.name;
    const std::string message = diag.format_all();
    EXPECT_NE(message.find(c.expected[0] == ':' ? path + c.expected : c.expected), std::string::npos) << c.name << ":\n"
                                                                                                      << message;
    fs::remove(path);
  }
  reasoner::Diagnostics diag;
  const std::string missing = ::testing::TempDir() + "restock_no_such_camera.yaml";
  EXPECT_FALSE(perception::load_camera_info(missing, diag));
  EXPECT_NE(diag.format_all().find(missing + ": error: cannot read camera_info file"), std::string::npos)
      << diag.format_all();
}

}  // namespace
}  // namespace restock::simulator
