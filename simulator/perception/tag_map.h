// Which AprilTag a product carries and where the tags sit on its cube.
//
// Products carry tag36h11 tags (libapriltag's family, 587 codes: ids 0..586). A product's tag id
// is the number its name ends with (`april_tag_cube_8` carries id 8); an explicit entry in a
// TagMap overrides that rule, and a name without a trailing number (or one beyond the family)
// carries no tag: it is drawn as a plain cube and cannot be detected.
//
// Every product cube carries its tag on the top and on the four sides (not on the bottom). The
// tag's black square is `tag_size_m` wide (apriltag's "tag size"); its one-cell white ring and the
// rest of the face are white. A face's frame: origin at the face's centre, z out of the cube, y
// towards the top of the tag's image, x to its right (seen from outside). On the sides the tag's
// top points up (cube +z); on the top face it points along cube +x.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Simbody.h>

namespace restock::simulator::perception {

/// tag36h11 has this many codes.
constexpr int kTag36h11Codes = 587;

class TagMap {
 public:
  /// An explicit id for a name (overrides the trailing-number rule, both ways).
  void set(const std::string& name, int id);
  /// The id a product carries, or nullopt (no trailing number, or outside the family).
  std::optional<int> id(const std::string& name) const;
  /// The product name of an id: an explicit entry, else "april_tag_cube_<id>".
  std::string name(int id) const;

 private:
  std::map<std::string, int> by_name_;
  std::map<int, std::string> by_id_;
};

/// The number a name ends with ("april_tag_cube_8" -> 8), or nullopt.
std::optional<int> trailing_number(const std::string& name);

/// The tag's image as libapriltag renders it (tag36h11: 10 x 10 cells, the outer ring white, the
/// 8 x 8 black-bordered square inside), row-major from the top-left, 0 black and 255 white.
struct TagImage {
  int cells = 0;         // total_width (10 for tag36h11)
  int border_cells = 0;  // width_at_border (8): the cells the tag size spans
  std::vector<unsigned char> pixels;
};
TagImage tag36h11_image(int id);

enum class Face { Top, Front, Left, Back, Right };  // Front is cube +x, Left +y, Back -x, Right -y
constexpr std::array<Face, 5> kTaggedFaces = {Face::Top, Face::Front, Face::Left, Face::Back, Face::Right};
const char* face_name(Face face);

/// A tagged face's frame in the product's (cube centre) frame, for a cube of edge `size_m`.
SimTK::Transform pose_product_face(Face face, double size_m);

}  // namespace restock::simulator::perception
