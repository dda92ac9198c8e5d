#include "simulator/report/map.h"

#include <algorithm>
#include <cmath>

#include <png.h>
#include <opencv2/imgproc.hpp>

#include "simulator/model/kinematics.h"

namespace restock::simulator::report {

namespace {

cv::Scalar kind_colour(const std::string& kind) {  // BGR
  if (kind == "refrigerated") return {220, 160, 60};
  if (kind == "shelf") return {60, 170, 60};
  if (kind == "bin") return {60, 60, 200};
  if (kind == "freezer") return {230, 220, 120};
  if (kind == "stock") return {150, 150, 150};
  return {40, 150, 230};
}

}  // namespace

bool write_png(const std::string& path, const cv::Mat& bgr) {
  // libpng's simplified API: OpenCV's image codecs would bring GDAL and some 150 libraries into
  // every restock process.
  if (bgr.type() != CV_8UC3 || !bgr.isContinuous()) return false;
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = static_cast<png_uint_32>(bgr.cols);
  image.height = static_cast<png_uint_32>(bgr.rows);
  image.format = PNG_FORMAT_BGR;
  bool ok = png_image_write_to_file(&image, path.c_str(), 0, bgr.data, static_cast<png_int_32>(bgr.step[0]), nullptr);
  png_image_free(&image);
  return ok;
}

bool write_map_png(const std::string& path, const world::Scene& scene, const SimTK::State& state,
                   const std::map<std::string, std::string>& goal_kind, const std::string& caption) {
  const auto& world = scene.world();
  double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
  auto grow = [&](double x, double y) {
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  };
  for (const auto& w : world.waypoints) grow(w.x_m, w.y_m);
  for (const auto& t : world.tables) grow(t.x_m, t.y_m);
  const double margin = 0.8, scale = 160;  // metres, pixels per metre
  x0 -= margin, x1 += margin, y0 -= margin, y1 += margin;
  const int width = static_cast<int>((y1 - y0) * scale), height = static_cast<int>((x1 - x0) * scale) + 56;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(250, 250, 250));
  // Store x points up the picture, y to the left (seen from above).
  auto px = [&](double x, double y) {
    return cv::Point2f(static_cast<float>((y1 - y) * scale), static_cast<float>((x1 - x) * scale) + 30);
  };
  auto box = [&](double cx, double cy, double yaw, double along, double across, const cv::Scalar& colour, bool fill) {
    std::vector<cv::Point> corners;
    for (auto [a, b] : {std::pair{1, 1}, {1, -1}, {-1, -1}, {-1, 1}}) {
      double dx = a * along / 2, dy = b * across / 2;
      corners.push_back(px(cx + dx * std::cos(yaw) - dy * std::sin(yaw), cy + dx * std::sin(yaw) + dy * std::cos(yaw)));
    }
    if (fill)
      cv::fillConvexPoly(img, corners, colour, cv::LINE_AA);
    else
      cv::polylines(img, corners, true, colour, 2, cv::LINE_AA);
  };
  for (const auto& t : world.tables) {
    box(t.x_m, t.y_m, t.yaw_rad, t.depth_m, t.width_m, kind_colour(t.kind) * 0.35 + cv::Scalar(165, 165, 165), true);
    box(t.x_m, t.y_m, t.yaw_rad, t.depth_m, t.width_m, kind_colour(t.kind), false);
    cv::putText(img, t.label, px(t.x_m + t.depth_m / 2 + 0.12, t.y_m + t.width_m / 2), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  }
  for (const auto& w : world.waypoints) {
    cv::circle(img, px(w.x_m, w.y_m), 3, cv::Scalar(120, 120, 120), -1, cv::LINE_AA);
    cv::putText(img, w.name, px(w.x_m - 0.08, w.y_m + 0.1), cv::FONT_HERSHEY_SIMPLEX, 0.33, cv::Scalar(120, 120, 120),
                1, cv::LINE_AA);
  }
  for (const auto& r : scene.robots()) {
    const auto& base = scene.matter.getMobilizedBody(r.model.joints[r.base_joint].body);
    double yaw = base.getOneQ(state, 0), x = base.getOneQ(state, 1), y = base.getOneQ(state, 2);
    box(x, y, yaw, 0.5, 0.5, cv::Scalar(90, 90, 90), false);
    cv::line(img, px(x, y), px(x + 0.3 * std::cos(yaw), y + 0.3 * std::sin(yaw)), cv::Scalar(90, 90, 90), 2,
             cv::LINE_AA);
    SimTK::Vec3 tcp = model::pose_ground_link(scene.matter, state, *r.tcp).p();
    cv::circle(img, px(tcp[0], tcp[1]), 4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    // The name behind the robot, away from the table it faces.
    cv::putText(img, r.name, px(x - 0.36 * std::cos(yaw), y - 0.36 * std::sin(yaw) + 0.2), cv::FONT_HERSHEY_SIMPLEX,
                0.4, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  }
  for (const auto& p : scene.products()) {
    SimTK::Transform pose = scene.pose_ground_product(state, p);
    SimTK::Vec3 x_axis = pose.R().x();
    auto it = goal_kind.find(p.tag);
    cv::Scalar colour = it == goal_kind.end() ? cv::Scalar(0, 0, 0) : kind_colour(it->second);
    box(pose.p()[0], pose.p()[1], std::atan2(x_axis[1], x_axis[0]), p.size_m, p.size_m, colour, true);
    if (pose.p()[2] < 0.1)  // on the floor: ringed in red
      cv::circle(img, px(pose.p()[0], pose.p()[1]), 9, cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
  }
  cv::putText(img, caption, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(20, 20, 20), 1, cv::LINE_AA);
  // Legend: products are coloured by the kind of table the rules send them to.
  std::vector<std::string> kinds;
  for (const auto& t : world.tables)
    if (t.kind != "stock" && std::find(kinds.begin(), kinds.end(), t.kind) == kinds.end()) kinds.push_back(t.kind);
  int x = 8;
  cv::putText(img, "product goes to:", cv::Point(x, height - 10), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(60, 60, 60),
              1, cv::LINE_AA);
  x += 120;
  for (const auto& kind : kinds) {
    cv::rectangle(img, cv::Rect(x, height - 20, 10, 10), kind_colour(kind), -1);
    cv::putText(img, kind, cv::Point(x + 14, height - 10), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(60, 60, 60), 1,
                cv::LINE_AA);
    x += 24 + 8 * static_cast<int>(kind.size());
  }
  return write_png(path, img);
}

}  // namespace restock::simulator::report
