// Localization of the robot's base from the table landmarks it sees: a small pose graph solved
// by Levenberg-Marquardt on sparse normal equations, factorised by SuiteSparse CHOLMOD.
//
// The graph. Nodes are planar poses (x, y, yaw in ground): the base at each time the robot
// looked (one node per add_odometry), and, when `unknown_tags` is on, the tags it saw that are no
// landmark (products). Factors:
//   - a prior on the first base node: the odometry's first reading, very loosely; it fixes the
//     gauge, and landmarks outweigh it by orders of magnitude;
//   - odometry between consecutive base nodes: the relative pose of their readings, with a
//     standard deviation growing with the distance travelled and the turn made;
//   - a landmark sighting on a base node: the tag's position in the base frame (3-D: its height,
//     known from the landmark's pose, tells how far along the line of sight PnP erred) and its
//     yaw in the base frame, against the landmark's known pose in ground; the covariance is
//     that of a tag seen at that distance and incidence (lateral error small, error along the
//     line of sight growing with the square of the distance, both with the pixel noise);
//   - a sighting of an unknown tag: its planar pose relative to the base node.
// Sightings carry a Huber kernel, so that one bad pose (IPPE's wrong twin) cannot drag the rest;
// the solve converges without it first and then with it (from an odometry that drifted far every
// sighting looks like an outlier, and the kernel would let the odometry win).
// The normal equations' pattern is analysed once per graph structure (cholmod_analyze: fill-
// reducing ordering and symbolic factor) and factorised numerically at every iteration.
//
// A tag's planar yaw: the heading of its normal when the tag stands upright (normal within 45
// degrees of level), else of its image's up (y) axis; rotation about the vertical adds to it.
//
// Frames and units: base = base_link (the planar joint's child, its origin on the floor);
// camera = camera_link (x along the view, as camera.h); metres, radians.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include <Simbody.h>

#include "simulator/perception/landmarks.h"
#include "simulator/perception/odometry.h"
#include "simulator/perception/tags.h"
#include "simulator/world/scene.h"

namespace restock::simulator::perception {

struct LocalizerOptions {
  /// The first base node's prior (standard deviations about the odometry's first reading): a
  /// gauge more than a belief, so that it moves a landmark-fixed estimate by micrometres only.
  double prior_sigma_m = 10, prior_sigma_rad = 3;
  /// Odometry between two looks: sigma = a + b * distance (+ c * |turn| for the yaw).
  double odometry_sigma_m = 0.002, odometry_sigma_m_per_m = 0.05;
  double odometry_sigma_rad = 0.002, odometry_sigma_rad_per_m = 0.03, odometry_sigma_rad_per_rad = 0.03;
  /// Sightings: the noise of a tag's corners (pixels) and the camera's focal length (pixels)
  /// give a tag's lateral error (d / f * pixel sigma), its error along the line of sight
  /// (d^2 / (f * size * cos incidence) * pixel sigma) and its yaw's (yaw_factor * that / d).
  double pixel_sigma_px = 0.3, focal_px = 525, yaw_factor = 3;
  /// Added to every sighting: the camera's kinematics and the landmarks' survey (sigma).
  double sighting_floor_m = 0.0005, sighting_floor_rad = 0.003;
  /// Sightings of tags that are no landmark become nodes of their own (off: ignored); their tags
  /// are this size (knowledge::Geometry::tag_size_m).
  bool unknown_tags = false;
  double product_tag_size_m = 0.045;
  /// Huber kernel on sightings, in standard deviations (0: plain least squares).
  double huber_k = 3;
  int max_iterations = 50;
};

/// The latest base pose and what it rests on.
struct BaseEstimate {
  PlanarPose pose_ground_base;
  /// Covariance of (x, y, yaw): m^2, m rad, rad^2.
  SimTK::Mat33 covariance;
  /// The odometry's frame in ground: a later reading r is at compose(pose_ground_odometry, r).
  PlanarPose pose_ground_odometry;
  int base_nodes = 0, landmark_sightings = 0, tag_sightings = 0;
  int iterations = 0;
  double cost = 0;         // half the sum of squared whitened residuals (robust) at the solution
  double solve_ms = 0;     // CPU time of estimate()
  int analyses = 0;        // cholmod_analyze calls so far (once per graph structure)
  int factorizations = 0;  // cholmod_factorize calls in this estimate
};

/// Sighting noise as LocalizerOptions models it: the tag's position covariance (m^2) in the
/// base frame and its yaw's standard deviation, for a tag of `size_m` at `pose_base_tag` seen
/// from `pose_base_camera` (camera_link).
struct SightingNoise {
  SimTK::Mat33 position_covariance_base;
  double yaw_sigma_rad = 0;
};
SightingNoise sighting_noise(const SimTK::Transform& pose_base_camera, const SimTK::Transform& pose_base_tag,
                             double size_m, const LocalizerOptions& options);

/// The camera_link's pose in base_link from the robot's kinematics (`state` realized to
/// Position): what add_sighting takes. Independent of where the base is.
std::optional<SimTK::Transform> pose_base_camera(const world::Scene& scene, const SimTK::State& state,
                                                 const world::SceneRobot& robot,
                                                 const std::string& camera_link = "camera_link");

/// The planar pose of base_link that the planar joint's coordinates give (x, y, yaw).
PlanarPose pose_ground_base(const world::Scene& scene, const SimTK::State& state, const world::SceneRobot& robot);

/// A tag's planar yaw for a rotation in a z-up frame (see the header comment).
double planar_yaw(const SimTK::Rotation& rotation_frame_tag);

class Localizer {
 public:
  explicit Localizer(std::vector<Landmark> landmarks, const LocalizerOptions& options = {});
  ~Localizer();
  Localizer(Localizer&&) noexcept;
  Localizer& operator=(Localizer&&) noexcept;

  /// A new base node where the odometry says the base is now (`pose_odometry_base`: the pose
  /// the robot believes, in ground). `travelled_m`: the path length since the previous node
  /// (negative: the straight distance between the two readings). Returns the node's index.
  int add_odometry(const PlanarPose& pose_odometry_base, double travelled_m = -1);

  /// A tag seen from the latest base node: `detection.pose_camera_tag` (optical frame, as the
  /// detector gives it) and the camera_link's pose in base_link at that time (pose_base_camera()).
  /// A landmark's sighting is kept; any other tag only with `unknown_tags` (by its id). False
  /// (nothing added) without a base node, for an id that is neither, or for a non-finite pose.
  bool add_sighting(const Detection& detection, const SimTK::Transform& pose_base_camera);
  /// Every detection of a frame that add_sighting takes; returns how many it took.
  int add_sightings(const std::vector<Detection>& detections, const SimTK::Transform& pose_base_camera);
  /// The same from the tag's pose in base_link, with its noise.
  bool add_sighting(int id, const SimTK::Transform& pose_base_tag, const SightingNoise& noise);

  /// Solves the graph: the latest base node's pose and covariance. nullopt when no landmark has
  /// been seen (odometry alone: nothing to correct it by) or the solve fails.
  std::optional<BaseEstimate> estimate();

  /// The estimate of a product tag's planar pose (unknown_tags), after estimate().
  std::optional<PlanarPose> tag_pose(int id) const;

  int base_nodes() const;
  int landmark_sightings() const;
  const std::vector<Landmark>& landmarks() const;
  const LocalizerOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace restock::simulator::perception
