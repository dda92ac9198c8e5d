// The fixed AprilTags on the tables that the robot localizes itself by.
//
// Rule (no world-file key yet): the k-th table of knowledge::World::tables (0-based, in world
// order) carries two tag36h11 tags, ids 586 - 2k and 585 - 2k, counted down from the top of the
// family so that they stay clear of the product tags (which are numbered from 0 up). A table
// beyond the 293rd has none. An id that is a table's landmark is a landmark, whatever a product
// list says: the detector marks its detections as landmarks and never as products.
//
// Where: the table top is covered by its slot grid (rules/slots.dl: a 0.4 m deep top holds four
// rows at 0.1 m pitch, 2 cm from its edges), so a tag lying on it would sit under a product. The
// tags are on the top's front edge, the one facing the table's waypoint (the robot's side), on a
// vertical white plate flush with the slab's edge face that hangs from the top surface down
// (an apron board: the slab's own edge is 4 cm high, less than a tag with its white ring). Each
// tag's centre is `kLandmarkInsetM` in from a corner along the edge: 586 - 2k on the left corner
// as the robot sees the table (the top's +y), 585 - 2k on the right. Nothing the robot reaches
// or places is there, and the head camera at the waypoint sees both tags of a table in one view.
//
// Size: the world's tag_size_m (45 mm by default), the same as the products' tags.
// Tag frame as in tags.h: origin at the tag's centre, x to the right of its image, y up (ground
// +z for these plates), z out of the plate (towards the waypoint).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Simbody.h>

#include "reasoner/knowledge/store.h"

namespace restock::simulator::perception {

/// The first table's landmark ids; table k has kFirstLandmarkId - 2k and kFirstLandmarkId - 2k - 1.
constexpr int kFirstLandmarkId = 586;
/// From a table's corner to its landmark's centre, along the front edge (metres).
constexpr double kLandmarkInsetM = 0.1;

struct Landmark {
  int id = -1;
  std::string table;                             // the table it is fixed to
  SimTK::Transform pose_ground_tag;              // tag frame as in tags.h
  double size_m = 0.045;                         // the black square's edge (apriltag's tag size)
  double plate_width_m = 0, plate_height_m = 0;  // the white plate it is printed on, centred on the tag
  /// A name that is no product's: "<table>_landmark_<id>".
  std::string name() const;
};

/// The landmarks of every table of `world`, by table in world order, left corner first.
std::vector<Landmark> table_landmarks(const knowledge::World& world);

/// The landmark with this id among `landmarks`, or nullptr.
const Landmark* find_landmark(const std::vector<Landmark>& landmarks, int id);

}  // namespace restock::simulator::perception
