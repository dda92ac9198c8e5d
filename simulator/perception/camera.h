// The robot's camera: intrinsics from a ROS camera_info YAML file, and an OSMesa offscreen
// renderer that draws the simulated store as the camera sees it.
//
// Frames. A camera pose is given as the pose in ground of a frame in the robot's `camera_link`
// convention (as the URDF documents it): x along the viewing direction, y left, z up in the image.
// The optical frame (OpenCV, ROS *_optical_frame) has z forward, x right, y down; GL's eye frame
// has x right, y up and looks along -z. The renderer projects exactly with the camera matrix K:
// a point at optical (x, y, z) lands at pixel u = fx x/z + cx, v = fy y/z + cy, with OpenCV's
// convention that pixel (0, 0)'s centre is at (0, 0). Lens distortion, when the file gives any,
// is applied to the rendered image by remapping, so the image is what a real lens would give.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Simbody.h>
#include <opencv2/core.hpp>

#include "reasoner/diagnostics.h"
#include "simulator/perception/tag_map.h"
#include "simulator/world/scene.h"

namespace restock::simulator::perception {

/// Intrinsics as in a ROS sensor_msgs/CameraInfo file.
struct CameraInfo {
  std::string file, camera_name;
  int width = 640, height = 480;
  cv::Matx33d K{525, 0, 320, 0, 525, 240, 0, 0, 1};
  std::string distortion_model = "plumb_bob";  // plumb_bob (5) or rational_polynomial (8)
  std::vector<double> distortion;              // empty or all zero: none
  bool has_distortion() const;
};

/// Reads a camera_info YAML file (image_width, image_height, camera_matrix {rows: 3, cols: 3,
/// data: [9]}, optional distortion_model and distortion_coefficients {rows: 1, cols: n, data: [n]};
/// camera_name, rectification_matrix, projection_matrix, binning and roi are accepted and
/// ignored). Errors name file:line:col of the node at fault; nullopt when there is any.
std::optional<CameraInfo> load_camera_info(const std::string& path, reasoner::Diagnostics& diag);

/// The shipped head camera: simulator/robots/head_camera.yaml.
std::string default_camera_info_file();

/// Rotation of the optical frame (z forward, x right, y down) in the camera_link frame.
SimTK::Rotation rotation_link_optical();
/// Rotation of GL's eye frame (x right, y up, looking along -z) in the camera_link frame.
SimTK::Rotation rotation_link_gl();

/// A camera pose in the camera_link convention at `eye`, looking at `target`, image up as close
/// to ground +z as it can be (ground +x when looking straight down).
SimTK::Transform look_at(const SimTK::Vec3& eye_ground, const SimTK::Vec3& target_ground);

/// The pose in ground of a robot's `camera_link` in the state (realized to Position); nullopt
/// when the robot model has no such link.
std::optional<SimTK::Transform> pose_ground_camera(const world::Scene& scene, const SimTK::State& state,
                                                   const world::SceneRobot& robot,
                                                   const std::string& camera_link = "camera_link");

/// Head joint values that point the camera's axis at a target point.
struct HeadAim {
  double pan = 0, tilt = 0;
  double error_rad = 0;    // angle between the camera's axis and the target after aiming
  bool reachable = false;  // within the joints' limits and error below 1 mrad
};
/// Aims `robot`'s head (head_pan, head_tilt joints) at `target_ground` from the rest of the
/// configuration in `state` (not changed). Iterates on the camera's forward kinematics, so any
/// pan-about-vertical, tilt-about-horizontal head works, whatever the camera's offset.
HeadAim aim_head(const world::Scene& scene, const SimTK::State& state, const world::SceneRobot& robot,
                 const SimTK::Vec3& target_ground, const std::string& camera_link = "camera_link");

/// What the renderer draws and how the image is degraded.
struct RenderOptions {
  double near_m = 0.02, far_m = 40;
  bool draw_robots = true;
  bool draw_landmarks = true;  // the tables' fixed tags (landmarks.h)
  /// Samples per pixel along each axis (1 to 4), averaged: anti-aliased edges, at k^2 the
  /// rasterising cost. Fixed when the renderer is created.
  int supersample = 1;
  /// Gaussian blur (standard deviation in pixels, 0: none) then additive Gaussian noise
  /// (standard deviation in grey levels of 255, 0: none), from a generator seeded with `seed`
  /// when the renderer is created (each frame draws fresh noise; two renderers, the same frames).
  double blur_sigma_px = 0, noise_sigma = 0;
  std::uint64_t seed = 1;
  /// Cube faces carry their tags (tag_map.h); the product list's names map to ids by `tags`.
  TagMap tags;
};

/// Offscreen renderer (OSMesa, legacy fixed-function GL, software rasterised). Not thread-safe:
/// one renderer per thread; several renderers may live in one thread (each render makes its own
/// context current).
class Renderer {
 public:
  /// nullptr with an error in diag when OSMesa cannot give a context of the camera's size.
  static std::unique_ptr<Renderer> create(const CameraInfo& camera, reasoner::Diagnostics& diag,
                                          const RenderOptions& options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Draws the floor, the table tops (slab and legs) with their landmark tags, every product cube
  /// with its tags, and (unless disabled) every robot's link visuals, with one directional light
  /// and ambient light, from a camera at `pose_ground_camera` (camera_link convention). `state`
  /// must be realized to Position. Returns a BGR image (CV_8UC3, top row first) of the camera's size.
  cv::Mat render(const world::Scene& scene, const SimTK::State& state, const SimTK::Transform& pose_ground_camera);

  const CameraInfo& camera() const { return camera_; }
  RenderOptions& options() { return options_; }

 private:
  Renderer() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  CameraInfo camera_;
  RenderOptions options_;
};

}  // namespace restock::simulator::perception
