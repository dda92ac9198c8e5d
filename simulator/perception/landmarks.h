// The fixed AprilTags on the tables that the robot localizes itself by.
//
// Rule (no world-file key yet): the k-th table of knowledge::World::tables (0-based, in world
// order) carries two tag36h11 tags, ids 586 - 2k and 585 - 2k, counted down from the top of the
// family so that they stay clear of the product tags (which are numbered from 0 up). A table
// beyond the 293rd has none. An id that is a table's landmark is a landmark, whatever a product
// list says: the detector marks its detections as landmarks and never as products.
//
// Where: the table top is covered by its slot grid (rules/slots.dl: a 0.4 m deep top holds four
// rows at 0.1 m pitch, 2 cm from its edges), so a tag lying on it would sit under a product. Each
// table has instead a small white sign board standing on the top's far edge, behind the last row
// of slots, facing the waypoint (the robot's side): its tags are upright, their centres
// `kLandmarkHeightM` above the top surface, higher than any product in front of them reaches in
// the camera's view, and `kLandmarkInsetM` in from the corners along the edge; 586 - 2k on the
// left as the robot sees the table (the top's +y), 585 - 2k on the right. From the waypoint the
// head camera sees both tags in one view with the table top, nearly face on (25-35 degrees) at
// ~1.1 m. The boards are drawn, not simulated: no contact, nothing the arm's motions avoid (a
// product in the last row stands 1.5 cm clear of a board).
//
// The front edge (an apron board below it, as the slab's own edge is 4 cm high, less than a tag
// with its white ring) was measured too (tests/benchmarks/sim/localization_bench): closer (0.8-0.9
// m) but seen 50-56 degrees below the horizontal, near the head's 60-degree limit, and at 46-56
// degrees incidence. Its median error was lower (0.05-0.08 mm against 0.1-0.2), but from a base
// drifted by 5-10 cm a tag was now and then missed or at the frame's edge (errors of 2-4 mm, one
// landmark missed on a tour), where the far edge's boards were seen in every look (at most 1.3 mm).
//
// Size: the world's tag_size_m (45 mm by default), the same as the products' tags.
// Tag frame as in tags.h: origin at the tag's centre, x to the right of its image, y up (ground
// +z), z out of the board (towards the waypoint).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Simbody.h>

#include "reasoner/knowledge/store.h"

namespace restock::simulator::perception {

/// The first table's landmark ids; table k has kFirstLandmarkId - 2k and kFirstLandmarkId - 2k - 1.
constexpr int kFirstLandmarkId = 586;
/// From a table's corner to its landmark's centre, along the edge (metres).
constexpr double kLandmarkInsetM = 0.1;
/// A landmark's centre above the table's top surface (metres).
constexpr double kLandmarkHeightM = 0.1;
/// The sign board's thickness, behind its printed face (metres).
constexpr double kLandmarkBoardThicknessM = 0.005;

struct Landmark {
  int id = -1;
  std::string table;                 // the table it is fixed to
  SimTK::Transform pose_ground_tag;  // tag frame as in tags.h
  double size_m = 0.045;             // the black square's edge (apriltag's tag size)
  /// The white board it is printed on: its face's rectangle in the tag's x-y plane (tag frame).
  SimTK::Vec2 board_min_m{0}, board_max_m{0};
  /// A name that is no product's: "<table>_landmark_<id>".
  std::string name() const;
};

/// The landmarks of every table of `world`, by table in world order, left corner first.
std::vector<Landmark> table_landmarks(const knowledge::World& world);

/// The point midway between a table's landmarks (ground): where the head looks to see them all.
/// nullopt when the table has none.
std::optional<SimTK::Vec3> landmarks_centre(const std::vector<Landmark>& landmarks, const std::string& table);

/// The landmark with this id among `landmarks`, or nullptr.
const Landmark* find_landmark(const std::vector<Landmark>& landmarks, int id);

}  // namespace restock::simulator::perception
