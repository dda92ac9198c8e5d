// The robots' eyes: a robot's head camera renders the scene as it sees it (OSMesa) and finds the
// AprilTags in the frame, and a look that misses what it looks for looks around. What the
// dispatcher knows of where products are comes from here, never from the simulation's state.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Simbody.h>
#include <opencv2/core.hpp>

#include "reasoner/diagnostics.h"
#include "reasoner/knowledge/store.h"
#include "simulator/perception/camera.h"
#include "simulator/perception/tags.h"
#include "simulator/world/scene.h"

namespace restock::simulator::dispatch {

/// One frame of the head camera and what was found in it.
struct View {
  cv::Mat image;                        // BGR, the camera's size
  SimTK::Transform pose_ground_camera;  // camera_link convention
  SimTK::Vec3 target{0};                // the point the head was aimed at
  std::vector<perception::Detection> detections;
  std::vector<perception::ProductSighting> products;
};

/// A product's pose as seen, over one or more views: the position averaged over the sightings
/// weighted by their detections' strength, the yaw of the strongest.
struct Seen {
  std::string tag;
  SimTK::Transform pose_ground_product;
  std::string support;  // the table top (or "floor") it stands on, "" when on none
  int views = 0;
  double weight = 0;
};

class Eyes {
 public:
  /// The camera of the world's robots (world.geometry.camera_file, else the shipped head camera),
  /// its image blurred and noisy as given (perception::RenderOptions; seeded); nullptr with
  /// located errors when its camera_info file is bad or OSMesa gives no context.
  static std::unique_ptr<Eyes> create(const knowledge::World& world, const perception::TagMap& tags,
                                      double blur_sigma_px, double noise_sigma, unsigned seed,
                                      reasoner::Diagnostics& diag);

  /// What `robot`'s camera sees in `state` (realized to Position), aimed at `target`.
  View look(const world::Scene& scene, const SimTK::State& state, const world::SceneRobot& robot,
            const SimTK::Vec3& target);
  /// The camera's frame only (no detection), as the head stands in `state`.
  cv::Mat frame(const world::Scene& scene, const SimTK::State& state, const world::SceneRobot& robot);
  /// The same, with the head set to aim at `target` first (in a copy of `state`): the frame the
  /// camera gives once the head has turned.
  View glance(const world::Scene& scene, const SimTK::State& state, const world::SceneRobot& robot,
              const SimTK::Vec3& target);

  /// The frame with its detections drawn (outline, id, axes), each product's name, and a caption.
  cv::Mat annotate(const View& view, const std::string& caption) const;

  /// Points on a table top to look at, in order: its centre, then (looking around) its four
  /// quarters' centres, at the height of a product's top.
  std::vector<SimTK::Vec3> table_aims(const knowledge::Table& table) const;

  const perception::CameraInfo& camera() const { return camera_; }
  const perception::DetectorOptions& detector_options() const { return detector_->options(); }

 private:
  Eyes() = default;
  perception::CameraInfo camera_;
  double product_size_m_ = 0.06;
  std::unique_ptr<perception::Renderer> renderer_;
  std::unique_ptr<perception::TagDetector> detector_;
};

/// The tags of a run's products: the world's `tags:` entries, else the number a name ends with.
/// Two products with one id, or a product with none, are errors (in diag): nullopt.
std::optional<perception::TagMap> product_tags(const knowledge::World& world, const std::vector<std::string>& products,
                                               reasoner::Diagnostics& diag);

/// Adds the sightings of `view` to `seen` (one entry per product tag).
void accumulate(std::vector<Seen>& seen, const View& view);

}  // namespace restock::simulator::dispatch
