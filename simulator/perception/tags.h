// AprilTag detection on a camera frame and the tags' and products' poses in the ground frame.
//
// tag36h11 by libapriltag (decimate 1.5 by default), each tag's pose by OpenCV solvePnP
// (SOLVEPNP_IPPE_SQUARE) with the tag size (its black square, apriltag's convention) and the
// camera's intrinsics and distortion, then camera to ground through the camera's pose. apriltag
// puts pixel (0, 0)'s centre at (0.5, 0.5); corners are shifted to OpenCV's convention first.
//
// Tag frame (as OpenCV's square markers): origin at the tag's centre, x to the right of the tag's
// image, y towards its top, z out of the face. A product's pose follows from the face the tag is
// on (tag_map.h): a tag whose z points within 45 degrees of ground +z is on the top face,
// otherwise on a side; the sides are alike (the cube's yaw is known up to quarter turns, as its
// shape is), so a side tag is taken as the Front face. The centre is half an edge behind the tag
// whichever face it is.
//
// The tables' landmarks (landmarks.h) are detected too, each with its own size, and marked as
// landmarks: they are never taken for products.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Simbody.h>
#include <opencv2/core.hpp>

#include "reasoner/knowledge/store.h"
#include "simulator/perception/camera.h"
#include "simulator/perception/landmarks.h"
#include "simulator/perception/tag_map.h"

namespace restock::simulator::perception {

/// A level surface products may stand on: a table top (a rectangle in its top frame) or the
/// floor (unbounded).
struct Support {
  std::string name;
  SimTK::Transform pose_ground_top;  // z up, origin at the surface's centre
  double depth_m = 0, width_m = 0;   // along the frame's x and y; 0: unbounded
};

struct DetectorOptions {
  double tag_size_m = 0.045;     // knowledge::Geometry::tag_size_m
  double product_size_m = 0.06;  // knowledge::Geometry::product_size_m
  /// apriltag quad_decimate. 2 misses one or two of four 45 mm tags at 0.9 m from the head
  /// camera (26 px wide, seen 40-60 degrees off their normals); 1.5 finds them all at about 1.7x
  /// the time; 1 is needed beyond ~1.3 m.
  float decimate = 1.5f;
  float quad_sigma = 0;  // apriltag quad_sigma (Gaussian blur before quad detection)
  int threads = 1;
  bool refine_edges = true;
  int max_hamming = 1;              // bit errors corrected and accepted
  double min_decision_margin = 25;  // weaker detections are dropped
  TagMap tags;                      // id -> product name
  /// Products stand upright (on a table top or the floor, as the scene puts them): of IPPE's two
  /// solutions the one whose face is closer to level or upright is kept, and the product's pose is
  /// the tag's position moved half an edge straight down (top tag) or level behind it (side tag),
  /// turned about the vertical only. The tag's position is far better determined than its tilt
  /// (a 45 mm tag at 1 m: ~0.3 mm against a degree or two), so this takes the tilt's error out
  /// of the product's centre. Off: the centre is the tag's pose times the face's.
  bool upright_products = true;
  /// Upright products standing on a known surface: when the tag's estimate puts the product's
  /// bottom within `support_snap_m` of a support's height (over its rectangle), the tag's centre
  /// is placed where the ray through its centre pixel meets the height the tag must be at (the
  /// top face's or half an edge). The ray's direction is known to a tenth of a pixel; a small
  /// tag's distance, from its apparent size, is what PnP gets worst (a 45 mm tag at 1 m: ~5 mm,
  /// at 1.5 m: ~2 cm), so this makes the centre good to a millimetre or two. Empty: PnP only.
  std::vector<Support> supports;
  double support_snap_m = 0.04;
  /// Fixed tags: a detection of one of their ids is a landmark (Detection::landmark), its pose
  /// found with the landmark's own size; it is no product, whatever `tags` says of its id.
  std::vector<Landmark> landmarks;
};

/// The options for a world: its tag and product sizes, its table tops and the floor as supports,
/// its tables' landmarks.
DetectorOptions detector_options(const knowledge::World& world);

struct Detection {
  int id = -1;
  bool landmark = false;             // a table's fixed tag (DetectorOptions::landmarks), no product
  std::string tag;                   // product name (TagMap::name); a landmark's Landmark::name()
  SimTK::Transform pose_camera_tag;  // in the optical frame (z forward, x right, y down)
  SimTK::Transform pose_ground_tag;
  SimTK::Transform pose_ground_product;  // the cube's centre (see the header comment); a landmark: the tag's pose
  Face face = Face::Top;
  double decision_margin = 0;
  int hamming = 0;
  std::array<cv::Point2d, 4> corners;  // pixels (OpenCV convention), apriltag's order: counter-clockwise
                                       // in the image from the tag's bottom-left (bottom-left,
                                       // bottom-right, top-right, top-left of the tag's image)
  double distance_m = 0;               // camera to tag centre
  double incidence_rad = 0;            // between the tag's normal and the line of sight to the camera
  double area_px = 0;                  // of the corners' quadrilateral
  cv::Point2d centre;                  // pixel of the tag's centre (OpenCV convention)
  std::string support;                 // the support the product was placed on (""; PnP's pose alone)
  double reprojection_error_px = 0;    // RMS over the four corners
};

/// A camera's tag detector (apriltag state and its decoding tables: build once, reuse).
/// Not thread-safe.
class TagDetector {
 public:
  TagDetector(const CameraInfo& camera, const DetectorOptions& options = {});
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;

  /// Detects the tags in `image` (BGR CV_8UC3 or grey CV_8UC1, the camera's size) seen from
  /// `pose_ground_camera` (camera_link convention, as Renderer::render takes it). Sorted by id,
  /// then by decision margin (strongest first).
  std::vector<Detection> detect(const cv::Mat& image, const SimTK::Transform& pose_ground_camera);

  const DetectorOptions& options() const { return options_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  CameraInfo camera_;
  DetectorOptions options_;
};

/// One product as seen in a frame: its detections (a cube may show two or three tags) fused;
/// landmarks are left out.
struct ProductSighting {
  int id = -1;
  std::string tag;
  SimTK::Transform pose_ground_product;  // position: mean over the detections weighted by
                                         // weight(); orientation: the top tag's when seen, else
                                         // the best weighted detection's
  int detections = 0;
  double best_decision_margin = 0;
};
std::vector<ProductSighting> products_seen(const std::vector<Detection>& detections);

/// How much a detection's pose is to be trusted, relative to others: its area in pixels times
/// the cosine of its incidence (a tag seen small or edge-on has badly placed corners).
double weight(const Detection& detection);

/// Draws the detections on a copy of `image`: outline, id and name, and the tag's axes (x red,
/// y green, z blue, half a tag long).
cv::Mat draw_detections(const cv::Mat& image, const std::vector<Detection>& detections, const CameraInfo& camera,
                        double tag_size_m);

}  // namespace restock::simulator::perception
