#include "simulator/perception/tag_map.h"

#include <cctype>
#include <memory>

#include <apriltag/apriltag.h>
#include <apriltag/common/image_u8.h>
#include <apriltag/tag36h11.h>

namespace restock::simulator::perception {

using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

std::optional<int> trailing_number(const std::string& name) {
  std::size_t end = name.size(), begin = end;
  while (begin > 0 && std::isdigit(static_cast<unsigned char>(name[begin - 1]))) --begin;
  if (begin == end || end - begin > 6) return std::nullopt;
  return std::stoi(name.substr(begin));
}

void TagMap::set(const std::string& name, int id) {
  if (auto old = by_name_.find(name); old != by_name_.end()) by_id_.erase(old->second);
  by_name_[name] = id;
  by_id_[id] = name;
}

std::optional<int> TagMap::id(const std::string& name) const {
  if (auto it = by_name_.find(name); it != by_name_.end()) return it->second;
  std::optional<int> n = trailing_number(name);
  if (!n || *n >= kTag36h11Codes) return std::nullopt;
  // An id taken by an explicit entry belongs to that name only.
  if (by_id_.count(*n)) return std::nullopt;
  return n;
}

std::string TagMap::name(int id) const {
  if (auto it = by_id_.find(id); it != by_id_.end()) return it->second;
  return "april_tag_cube_" + std::to_string(id);
}

TagImage tag36h11_image(int id) {
  std::unique_ptr<apriltag_family_t, void (*)(apriltag_family_t*)> family(tag36h11_create(), tag36h11_destroy);
  TagImage out;
  if (id < 0 || id >= static_cast<int>(family->ncodes)) return out;
  std::unique_ptr<image_u8_t, void (*)(image_u8_t*)> image(apriltag_to_image(family.get(), id), image_u8_destroy);
  out.cells = family->total_width;
  out.border_cells = family->width_at_border;
  out.pixels.resize(static_cast<std::size_t>(image->width) * image->height);
  for (int r = 0; r < image->height; ++r)
    for (int c = 0; c < image->width; ++c)
      out.pixels[static_cast<std::size_t>(r) * image->width + c] = image->buf[r * image->stride + c];
  return out;
}

const char* face_name(Face face) {
  switch (face) {
    case Face::Top: return "top";
    case Face::Front: return "front";
    case Face::Left: return "left";
    case Face::Back: return "back";
    case Face::Right: return "right";
  }
  return "?";
}

Transform pose_product_face(Face face, double size_m) {
  const double h = size_m / 2;
  // Columns: the face's x (right), y (image up), z (out of the cube) in cube axes.
  auto frame = [](Vec3 x, Vec3 y, Vec3 z) {
    SimTK::Mat33 m;
    m.col(0) = x;
    m.col(1) = y;
    m.col(2) = z;
    return Rotation(m, true);
  };
  switch (face) {
    case Face::Top: return Transform(frame(Vec3(0, -1, 0), Vec3(1, 0, 0), Vec3(0, 0, 1)), Vec3(0, 0, h));
    case Face::Front: return Transform(frame(Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 0, 0)), Vec3(h, 0, 0));
    case Face::Left: return Transform(frame(Vec3(-1, 0, 0), Vec3(0, 0, 1), Vec3(0, 1, 0)), Vec3(0, h, 0));
    case Face::Back: return Transform(frame(Vec3(0, -1, 0), Vec3(0, 0, 1), Vec3(-1, 0, 0)), Vec3(-h, 0, 0));
    case Face::Right: return Transform(frame(Vec3(1, 0, 0), Vec3(0, 0, 1), Vec3(0, -1, 0)), Vec3(0, -h, 0));
  }
  return Transform();
}

}  // namespace restock::simulator::perception
