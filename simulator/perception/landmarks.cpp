#include "simulator/perception/landmarks.h"

#include "simulator/world/scene.h"

namespace restock::simulator::perception {

using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

std::string Landmark::name() const { return table + "_landmark_" + std::to_string(id); }

std::vector<Landmark> table_landmarks(const knowledge::World& world) {
  std::vector<Landmark> out;
  const double size = world.geometry.tag_size_m;
  // tag36h11: the image is 10 cells wide, the black square 8 of them; a cell of white beyond
  // the image's own white ring on either side; the board reaches down to the top surface.
  const double half_width = size * 10.0 / 16.0 + size / 8;
  // In the top's frame the far edge is at x = depth / 2; the board's face looks along -x. The
  // tag's x (right of its image, seen from the waypoint) is the top's -y, its y is up, its z -x.
  SimTK::Mat33 axes;
  axes.col(0) = Vec3(0, -1, 0);
  axes.col(1) = Vec3(0, 0, 1);
  axes.col(2) = Vec3(-1, 0, 0);
  const Rotation rotation_top_tag(axes, true);
  for (std::size_t k = 0; k < world.tables.size(); ++k) {
    const int left_id = kFirstLandmarkId - 2 * static_cast<int>(k);
    if (left_id - 1 < 0) break;
    const knowledge::Table& t = world.tables[k];
    const Transform top = world::Scene::pose_ground_table_top(t);
    const double x = t.depth_m / 2 - kLandmarkBoardThicknessM, y = t.width_m / 2 - kLandmarkInsetM;
    for (int side : {1, -1}) {
      Landmark l;
      l.id = side > 0 ? left_id : left_id - 1;
      l.table = t.name;
      l.pose_ground_tag = top * Transform(rotation_top_tag, Vec3(x, side * y, kLandmarkHeightM));
      l.size_m = size;
      l.board_min_m = SimTK::Vec2(-half_width, -kLandmarkHeightM);
      l.board_max_m = SimTK::Vec2(half_width, half_width);
      out.push_back(std::move(l));
    }
  }
  return out;
}

std::optional<Vec3> landmarks_centre(const std::vector<Landmark>& landmarks, const std::string& table) {
  Vec3 sum(0);
  int count = 0;
  for (const auto& l : landmarks)
    if (l.table == table) sum += l.pose_ground_tag.p(), ++count;
  if (count == 0) return std::nullopt;
  return sum / count;
}

const Landmark* find_landmark(const std::vector<Landmark>& landmarks, int id) {
  for (const auto& l : landmarks)
    if (l.id == id) return &l;
  return nullptr;
}

}  // namespace restock::simulator::perception
