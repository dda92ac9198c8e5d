#include "simulator/perception/tags.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "simulator/world/scene.h"

namespace restock::simulator::perception {

using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

struct TagDetector::Impl {
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;
  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);
    if (family) tag36h11_destroy(family);
  }
};

TagDetector::TagDetector(const CameraInfo& camera, const DetectorOptions& options)
    : impl_(std::make_unique<Impl>()), camera_(camera), options_(options) {
  impl_->family = tag36h11_create();
  impl_->detector = apriltag_detector_create();
  apriltag_detector_add_family_bits(impl_->detector, impl_->family, std::clamp(options.max_hamming, 0, 2));
  impl_->detector->quad_decimate = options.decimate;
  impl_->detector->quad_sigma = options.quad_sigma;
  impl_->detector->nthreads = std::max(1, options.threads);
  impl_->detector->refine_edges = options.refine_edges;
}

TagDetector::~TagDetector() = default;

DetectorOptions detector_options(const knowledge::World& world) {
  DetectorOptions o;
  o.tag_size_m = world.geometry.tag_size_m;
  o.product_size_m = world.geometry.product_size_m;
  for (const auto& t : world.tables)
    o.supports.push_back({t.name, world::Scene::pose_ground_table_top(t), t.depth_m, t.width_m});
  o.supports.push_back({"floor", Transform(), 0, 0});
  o.landmarks = table_landmarks(world);
  return o;
}

namespace {

Transform from_rvec_tvec(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  SimTK::Mat33 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = R(r, c);
  // Re-orthonormalised by Simbody (Rodrigues is orthonormal to rounding).
  return Transform(Rotation(m), Vec3(tvec[0], tvec[1], tvec[2]));
}

}  // namespace

std::vector<Detection> TagDetector::detect(const cv::Mat& image, const Transform& pose_ground_camera) {
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;
  if (!grey.isContinuous()) grey = grey.clone();
  image_u8_t frame{grey.cols, grey.rows, static_cast<std::int32_t>(grey.step[0]), grey.data};
  zarray_t* found = apriltag_detector_detect(impl_->detector, &frame);

  // OpenCV's IPPE_SQUARE order: top-left, top-right, bottom-right, bottom-left of the tag.
  auto square = [](double size_m) {
    const double s = size_m / 2;
    return std::vector<cv::Point3d>{{-s, s, 0}, {s, s, 0}, {s, -s, 0}, {-s, -s, 0}};
  };
  const std::vector<cv::Point3d> product_square = square(options_.tag_size_m);
  const Transform pose_ground_optical = pose_ground_camera * Transform(rotation_link_optical());
  std::vector<Detection> out;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* d = nullptr;
    zarray_get(found, i, &d);
    if (d->hamming > options_.max_hamming || d->decision_margin < options_.min_decision_margin) continue;
    Detection det;
    det.id = d->id;
    const Landmark* landmark = find_landmark(options_.landmarks, d->id);
    det.landmark = landmark != nullptr;
    det.tag = landmark ? landmark->name() : options_.tags.name(d->id);
    const std::vector<cv::Point3d> object = landmark ? square(landmark->size_m) : product_square;
    det.decision_margin = d->decision_margin;
    det.hamming = d->hamming;
    for (int k = 0; k < 4; ++k) det.corners[k] = cv::Point2d(d->p[k][0] - 0.5, d->p[k][1] - 0.5);
    det.centre = cv::Point2d(d->c[0] - 0.5, d->c[1] - 0.5);
    // apriltag's corners run bottom-left, bottom-right, top-right, top-left of the tag's image.
    const std::vector<cv::Point2d> pixels = {det.corners[3], det.corners[2], det.corners[1], det.corners[0]};
    // Both IPPE solutions: a small tag seen nearly face-on is ambiguous in its tilt.
    std::vector<cv::Vec3d> rvecs, tvecs;
    std::vector<double> errors;
    try {
      cv::solvePnPGeneric(object, pixels, camera_.K, camera_.distortion, rvecs, tvecs, false, cv::SOLVEPNP_IPPE_SQUARE,
                          cv::noArray(), cv::noArray(), errors);
    } catch (const cv::Exception&) {
      continue;
    }
    if (rvecs.empty()) continue;
    std::size_t best = 0;
    for (std::size_t k = 1; k < rvecs.size(); ++k)
      if (errors[k] < errors[best]) best = k;
    std::size_t chosen = best;
    if (options_.upright_products) {
      // Of the solutions that explain the corners about as well, the one whose face is closest
      // to level (top) or upright (side).
      double chosen_tilt = 10;
      for (std::size_t k = 0; k < rvecs.size(); ++k) {
        if (errors[k] > 3 * errors[best] + 0.3) continue;
        const Vec3 n = (pose_ground_optical * from_rvec_tvec(rvecs[k], tvecs[k])).R() * Vec3(0, 0, 1);
        const double nz = std::clamp(n[2], -1.0, 1.0);
        const double tilt = std::min(std::acos(nz), std::abs(std::asin(nz)));
        if (tilt < chosen_tilt) chosen = k, chosen_tilt = tilt;
      }
    }
    det.reprojection_error_px = errors[chosen];
    det.pose_camera_tag = from_rvec_tvec(rvecs[chosen], tvecs[chosen]);
    det.distance_m = det.pose_camera_tag.p().norm();
    det.pose_ground_tag = pose_ground_optical * det.pose_camera_tag;
    const Vec3 normal = det.pose_ground_tag.R() * Vec3(0, 0, 1);
    const Vec3 to_camera = pose_ground_camera.p() - det.pose_ground_tag.p();
    det.incidence_rad = std::acos(std::clamp(SimTK::dot(normal, to_camera) / to_camera.norm(), -1.0, 1.0));
    det.area_px = std::abs(cv::contourArea(std::vector<cv::Point2f>(det.corners.begin(), det.corners.end())));
    det.face = normal[2] > std::cos(SimTK::Pi / 4) ? Face::Top : Face::Front;
    const double h = options_.product_size_m / 2;
    if (det.landmark) {
      det.pose_ground_product = det.pose_ground_tag;
    } else if (!options_.upright_products) {
      det.pose_ground_product = det.pose_ground_tag * ~pose_product_face(det.face, options_.product_size_m);
    } else {
      // Level (top) or upright (side): turned about the vertical only; the tag's up is the
      // cube's +x on the top, its normal the cube's +x on a side.
      const Vec3 x_axis = det.face == Face::Top ? det.pose_ground_tag.R() * Vec3(0, 1, 0) : normal;
      const double yaw = std::atan2(x_axis[1], x_axis[0]);
      // From the tag's centre to the cube's: straight down, or level behind a side tag.
      const Vec3 inwards = det.face == Face::Top ? Vec3(0, 0, -h) : -h * Vec3(std::cos(yaw), std::sin(yaw), 0);
      Vec3 tag_centre = det.pose_ground_tag.p();
      // On a support: the tag's centre where the ray through its centre pixel meets its height.
      const double above_bottom = det.face == Face::Top ? 2 * h : h;
      const double bottom = tag_centre[2] - above_bottom;
      for (const Support& support : options_.supports) {
        const Vec3 on_top = ~support.pose_ground_top * tag_centre;
        if (std::abs(bottom - support.pose_ground_top.p()[2]) > options_.support_snap_m) continue;
        if (support.depth_m > 0 &&
            (std::abs(on_top[0]) > support.depth_m / 2 + h || std::abs(on_top[1]) > support.width_m / 2 + h))
          continue;
        std::vector<cv::Point2d> pixel = {det.centre}, normalised;
        cv::undistortPoints(pixel, normalised, camera_.K, camera_.distortion);
        const Vec3 ray = pose_ground_optical.R() * Vec3(normalised[0].x, normalised[0].y, 1);
        const double height = support.pose_ground_top.p()[2] + above_bottom;
        const double t = (height - pose_ground_optical.p()[2]) / ray[2];
        if (!(t > 0)) continue;
        tag_centre = pose_ground_optical.p() + t * ray;
        det.support = support.name;
        break;
      }
      det.pose_ground_product = Transform(Rotation(yaw, SimTK::ZAxis), tag_centre + inwards);
    }
    out.push_back(std::move(det));
  }
  apriltag_detections_destroy(found);
  std::sort(out.begin(), out.end(), [](const Detection& a, const Detection& b) {
    return a.id != b.id ? a.id < b.id : a.decision_margin > b.decision_margin;
  });
  return out;
}

std::vector<ProductSighting> products_seen(const std::vector<Detection>& detections) {
  std::map<int, std::vector<const Detection*>> by_id;
  for (const auto& d : detections)
    if (!d.landmark) by_id[d.id].push_back(&d);
  std::vector<ProductSighting> out;
  for (const auto& [id, list] : by_id) {
    ProductSighting s;
    s.id = id;
    s.tag = list.front()->tag;
    s.detections = static_cast<int>(list.size());
    Vec3 sum(0);
    double total = 0;
    const Detection* orientation = list.front();
    for (const Detection* d : list) {
      const double w = weight(*d);
      sum += w * d->pose_ground_product.p();
      total += w;
      s.best_decision_margin = std::max(s.best_decision_margin, d->decision_margin);
      const bool top = d->face == Face::Top, was_top = orientation->face == Face::Top;
      if ((top && !was_top) || (top == was_top && w > weight(*orientation))) orientation = d;
    }
    s.pose_ground_product = Transform(orientation->pose_ground_product.R(),
                                      total > 0 ? sum / total : list.front()->pose_ground_product.p());
    out.push_back(s);
  }
  return out;
}

double weight(const Detection& d) { return d.area_px * std::max(0.0, std::cos(d.incidence_rad)); }

cv::Mat draw_detections(const cv::Mat& image, const std::vector<Detection>& detections, const CameraInfo& camera,
                        double tag_size_m) {
  cv::Mat out;
  if (image.channels() == 1)
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  else
    out = image.clone();
  const double a = tag_size_m / 2;
  for (const auto& d : detections) {
    std::vector<cv::Point> outline;
    for (const auto& c : d.corners) outline.emplace_back(cvRound(c.x), cvRound(c.y));
    cv::polylines(out, outline, true, cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
    const SimTK::Mat33& R = d.pose_camera_tag.R().asMat33();
    cv::Matx33d Rcv;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) Rcv(r, c) = R(r, c);
    cv::Vec3d rvec, tvec(d.pose_camera_tag.p()[0], d.pose_camera_tag.p()[1], d.pose_camera_tag.p()[2]);
    cv::Rodrigues(Rcv, rvec);
    std::vector<cv::Point3d> axes = {{0, 0, 0}, {a, 0, 0}, {0, a, 0}, {0, 0, a}};
    std::vector<cv::Point2d> p;
    cv::projectPoints(axes, rvec, tvec, camera.K, camera.distortion, p);
    const cv::Scalar colours[3] = {{0, 0, 255}, {0, 200, 0}, {255, 0, 0}};
    for (int k = 0; k < 3; ++k) cv::line(out, p[0], p[k + 1], colours[k], 1, cv::LINE_AA);
    cv::putText(out, std::to_string(d.id), outline[2] + cv::Point(2, -2), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
  }
  return out;
}

}  // namespace restock::simulator::perception
