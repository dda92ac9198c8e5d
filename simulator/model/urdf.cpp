// URDF -> Simbody. The file is read twice: once with TinyXML (the parser urdfdom itself uses) for the
// structure checks that need line numbers and that urdfdom does not make (loops, a link that is the
// child of two joints, unsupported types and shapes), then with urdfdom for the values.
#include "simulator/model/urdf.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <utility>

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>

namespace restock::simulator::model {

using SimTK::Inertia;
using SimTK::MassProperties;
using SimTK::MobilizedBody;
using SimTK::Rotation;
using SimTK::Transform;
using SimTK::UnitVec3;
using SimTK::Vec3;

const Joint* RobotModel::joint(const std::string& name) const {
  for (const Joint& j : joints)
    if (j.name == name) return &j;
  return nullptr;
}

const Link* RobotModel::link(const std::string& name) const {
  for (const Link& l : links)
    if (l.name == name) return &l;
  return nullptr;
}

int RobotModel::joint_index(const std::string& name) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

std::string default_robot_file() { return RESTOCK_SOURCE_DIR "/simulator/robots/restock_mobile_manipulator.urdf"; }

namespace {

const char* const kWorldLink = "world";

// urdfdom reports through console_bridge, a process-wide sink: while a file is parsed, its messages
// are collected here instead of going to stderr.
class CapturedLog : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) messages.emplace_back(level, text);
  }
  std::vector<std::pair<console_bridge::LogLevel, std::string>> messages;
};

std::mutex& console_mutex() {
  static std::mutex m;
  return m;
}

// Where each named element of the file is, for messages that point at it.
struct XmlIndex {
  struct Place {
    int row = 0, column = 0;
  };
  std::map<std::string, Place> link_place, joint_place;
};

class Loader {
 public:
  Loader(const std::string& path, SimTK::SimbodyMatterSubsystem& matter, SimTK::GeneralForceSubsystem& forces,
         const UrdfOptions& options, reasoner::Diagnostics& diag)
      : path_(path),
        file_(std::make_shared<const std::string>(path)),
        matter_(matter),
        forces_(forces),
        options_(options),
        diag_(diag) {}

  std::optional<RobotModel> run();

 private:
  reasoner::SourceLocation at(int row, int column = 1) const {
    reasoner::SourceLocation loc;
    loc.file = file_;
    loc.line = row > 0 ? static_cast<std::uint32_t>(row) : 0;
    loc.column = row > 0 ? static_cast<std::uint32_t>(column > 0 ? column : 1) : 0;
    return loc;
  }
  reasoner::SourceLocation at_link(const std::string& name) const {
    auto it = index_.link_place.find(name);
    return it == index_.link_place.end() ? at(0) : at(it->second.row, it->second.column);
  }
  reasoner::SourceLocation at_joint(const std::string& name) const {
    auto it = index_.joint_place.find(name);
    return it == index_.joint_place.end() ? at(0) : at(it->second.row, it->second.column);
  }
  void error(const reasoner::SourceLocation& where, std::string message) {
    diag_.error(where, std::move(message));
    ++errors_;
  }

  bool read_text();
  bool check_structure();
  urdf::ModelInterfaceSharedPtr parse_values();
  bool check_inertias(const urdf::ModelInterface& model);
  bool build(const urdf::ModelInterface& model, RobotModel& robot);
  bool add_mobilizer(const urdf::Joint& joint, const MassProperties& mass, SimTK::MobilizedBodyIndex parent,
                     const Transform& pose_parentbody_parentlink, Joint& out);

  const std::string path_;
  const std::shared_ptr<const std::string> file_;
  SimTK::SimbodyMatterSubsystem& matter_;
  SimTK::GeneralForceSubsystem& forces_;
  const UrdfOptions& options_;
  reasoner::Diagnostics& diag_;
  std::string text_;
  XmlIndex index_;
  int errors_ = 0;
};

bool Loader::read_text() {
  std::ifstream in(path_, std::ios::binary);
  if (!in) {
    error(at(0), "cannot open robot file '" + path_ + "'");
    return false;
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  text_ = buffer.str();
  diag_.remember_source(path_, text_);
  return true;
}

std::string attribute(const TiXmlElement* e, const char* name) {
  const char* value = e->Attribute(name);
  return value ? value : "";
}

// The XML pass: names, references, joint types, shapes, and that the joints form one tree.
bool Loader::check_structure() {
  TiXmlDocument doc;
  doc.Parse(text_.c_str(), nullptr, TIXML_ENCODING_UTF8);
  if (doc.Error()) {
    error(at(doc.ErrorRow(), doc.ErrorCol()), std::string("robot file is not well-formed XML: ") + doc.ErrorDesc());
    return false;
  }
  const TiXmlElement* robot = doc.RootElement();
  if (!robot || robot->ValueStr() != "robot") {
    error(at(robot ? robot->Row() : 0), "robot file has no <robot> root element");
    return false;
  }

  for (const TiXmlElement* e = robot->FirstChildElement("link"); e; e = e->NextSiblingElement("link")) {
    const std::string name = attribute(e, "name");
    if (name.empty()) {
      error(at(e->Row(), e->Column()), "<link> without a name");
      continue;
    }
    auto [it, fresh] = index_.link_place.emplace(name, XmlIndex::Place{e->Row(), e->Column()});
    if (!fresh) {
      error(at(e->Row(), e->Column()), "link '" + name + "' is defined twice");
      diag_.note(at(it->second.row, it->second.column), "first definition of link '" + name + "'");
      continue;
    }
    for (const char* kind : {"visual", "collision"}) {
      for (const TiXmlElement* v = e->FirstChildElement(kind); v; v = v->NextSiblingElement(kind)) {
        const TiXmlElement* geometry = v->FirstChildElement("geometry");
        if (!geometry) {
          error(at(v->Row(), v->Column()), "link '" + name + "': <" + kind + "> without <geometry>");
          continue;
        }
        const TiXmlElement* shape = geometry->FirstChildElement();
        if (!shape) {
          error(at(geometry->Row(), geometry->Column()), "link '" + name + "': empty <geometry> in <" + kind + ">");
          continue;
        }
        const std::string shape_name = shape->ValueStr();
        if (shape_name != "box" && shape_name != "cylinder" && shape_name != "sphere") {
          error(at(shape->Row(), shape->Column()), "link '" + name + "': unsupported " + kind + " geometry <" +
                                                       shape_name + "> (only box, cylinder and sphere)");
        }
      }
    }
  }

  struct JointInfo {
    std::string name, parent, child;
  };
  std::vector<JointInfo> joints;
  static const std::set<std::string> kSupported = {"revolute", "continuous", "prismatic",
                                                   "fixed",    "floating",   "planar"};
  for (const TiXmlElement* e = robot->FirstChildElement("joint"); e; e = e->NextSiblingElement("joint")) {
    const std::string name = attribute(e, "name");
    const auto here = at(e->Row(), e->Column());
    if (name.empty()) {
      error(here, "<joint> without a name");
      continue;
    }
    auto [it, fresh] = index_.joint_place.emplace(name, XmlIndex::Place{e->Row(), e->Column()});
    if (!fresh) {
      error(here, "joint '" + name + "' is defined twice");
      diag_.note(at(it->second.row, it->second.column), "first definition of joint '" + name + "'");
      continue;
    }
    const std::string type = attribute(e, "type");
    if (type.empty()) {
      error(here, "joint '" + name + "' has no type");
    } else if (!kSupported.count(type)) {
      error(here, "joint '" + name + "': unsupported joint type '" + type +
                      "' (supported: revolute, continuous, prismatic, fixed, floating, planar)");
    }
    if (e->FirstChildElement("mimic")) diag_.warning(here, "joint '" + name + "': <mimic> is ignored");
    JointInfo info{name, "", ""};
    for (const char* role : {"parent", "child"}) {
      const TiXmlElement* r = e->FirstChildElement(role);
      const std::string link = r ? attribute(r, "link") : "";
      if (link.empty()) {
        error(here, "joint '" + name + "' has no " + role + " link");
      } else if (!index_.link_place.count(link)) {
        error(at(r->Row(), r->Column()),
              "joint '" + name + "': " + role + " link '" + link + "' is not defined in the file");
      }
      (std::string(role) == "parent" ? info.parent : info.child) = link;
    }
    if (!info.parent.empty() && info.parent == info.child)
      error(here, "joint '" + name + "' connects link '" + info.parent + "' to itself (a kinematic loop)");
    joints.push_back(info);
  }
  if (index_.link_place.empty()) error(at(robot->Row()), "robot has no links");
  if (errors_ > 0) return false;

  // Tree: every link has at most one parent joint, following parents never comes back, and there is
  // exactly one root.
  std::map<std::string, const JointInfo*> parent_joint;
  for (const JointInfo& j : joints) {
    auto [it, fresh] = parent_joint.emplace(j.child, &j);
    if (!fresh) {
      error(at_joint(j.name), "kinematic loop: link '" + j.child + "' is the child of joints '" + it->second->name +
                                  "' and '" + j.name + "'");
    }
  }
  if (errors_ > 0) return false;
  std::set<std::string> in_loop;
  for (const auto& [link, joint] : parent_joint) {
    std::set<std::string> seen{link};
    std::vector<std::string> chain{joint->name};
    for (auto p = parent_joint.find(joint->parent); p != parent_joint.end(); p = parent_joint.find(p->second->parent)) {
      if (!seen.insert(p->first).second) {
        if (in_loop.insert(p->first).second) {
          std::string names;
          for (const std::string& n : chain) names += (names.empty() ? "'" : ", '") + n + "'";
          error(at_joint(joint->name), "kinematic loop through joints " + names + " (back to link '" + p->first + "')");
          for (const std::string& n : seen) in_loop.insert(n);
        }
        break;
      }
      chain.push_back(p->second->name);
    }
  }
  if (errors_ > 0) return false;
  // The first root in the file is the robot's; any other is a link no joint attaches.
  std::vector<std::pair<int, std::string>> roots;
  for (const auto& [link, place] : index_.link_place)
    if (!parent_joint.count(link)) roots.emplace_back(place.row, link);
  std::sort(roots.begin(), roots.end());
  for (std::size_t i = 1; i < roots.size(); ++i) {
    error(at_link(roots[i].second), "link '" + roots[i].second + "' is not attached to the tree of root link '" +
                                        roots[0].second + "': no joint has it as its child");
  }
  return errors_ == 0;
}

urdf::ModelInterfaceSharedPtr Loader::parse_values() {
  CapturedLog captured;
  urdf::ModelInterfaceSharedPtr model;
  std::string exception;
  {
    std::lock_guard<std::mutex> lock(console_mutex());
    console_bridge::OutputHandler* previous = console_bridge::getOutputHandler();
    console_bridge::useOutputHandler(&captured);
    try {
      model = urdf::parseURDF(text_);
    } catch (const std::exception& e) {
      exception = e.what();
    }
    console_bridge::useOutputHandler(previous);
  }
  // urdfdom names the element in brackets: "Joint [x] ...", "link [x] ...".
  auto locate = [this](const std::string& message) {
    const auto open = message.find('['), close = message.find(']');
    if (open != std::string::npos && close != std::string::npos && close > open) {
      const std::string name = message.substr(open + 1, close - open - 1);
      if (index_.joint_place.count(name)) return at_joint(name);
      if (index_.link_place.count(name)) return at_link(name);
    }
    return at(0);
  };
  // One error per failed parse, at the first element a message names; urdfdom's messages go from
  // the detail up to the element ("Unable to parse component [zero]", "Malformed ... joint [j]").
  std::string failure;
  reasoner::SourceLocation where = at(0);
  for (const auto& [level, text] : captured.messages) {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      failure += (failure.empty() ? "" : "; ") + text;
      if (!where.known()) where = locate(text);
    } else {
      diag_.warning(locate(text), "URDF: " + text);
    }
  }
  if (!exception.empty()) failure += (failure.empty() ? "" : "; ") + exception;
  if (!model)
    error(where, "URDF: " + (failure.empty() ? std::string("the file does not describe a robot model") : failure));
  return model;
}

Transform to_transform(const urdf::Pose& pose) {
  double x = 0, y = 0, z = 0, w = 1;
  pose.rotation.getQuaternion(x, y, z, w);
  const SimTK::Quaternion q(w, x, y, z);  // normalizes
  return Transform(Rotation(q), Vec3(pose.position.x, pose.position.y, pose.position.z));
}

bool finite(double v) { return std::isfinite(v); }

// Mass, first mass moment and inertia about a body's origin, in the body's axes: sums over the links
// merged into the body.
struct MassSum {
  double mass_kg = 0;
  Eigen::Vector3d first_moment_kg_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_body_origin = Eigen::Matrix3d::Zero();

  void add(const urdf::Inertial& inertial, const Transform& pose_body_link) {
    const Transform pose_body_com = pose_body_link * to_transform(inertial.origin);
    Eigen::Matrix3d inertia_com;
    inertia_com << inertial.ixx, inertial.ixy, inertial.ixz,  //
        inertial.ixy, inertial.iyy, inertial.iyz,             //
        inertial.ixz, inertial.iyz, inertial.izz;
    Eigen::Matrix3d r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r(i, j) = pose_body_com.R()[i][j];
    const Eigen::Vector3d c(pose_body_com.p()[0], pose_body_com.p()[1], pose_body_com.p()[2]);
    const double m = inertial.mass;
    // Parallel axis theorem: about the body origin, m (|c|^2 E - c c^T) is added.
    inertia_body_origin +=
        r * inertia_com * r.transpose() + m * (c.dot(c) * Eigen::Matrix3d::Identity() - c * c.transpose());
    first_moment_kg_m += m * c;
    mass_kg += m;
  }

  MassProperties properties() const {
    if (mass_kg <= 0) return MassProperties(0, Vec3(0), Inertia(0));
    const Eigen::Matrix3d i = 0.5 * (inertia_body_origin + inertia_body_origin.transpose());
    const Eigen::Vector3d com = first_moment_kg_m / mass_kg;
    return MassProperties(mass_kg, Vec3(com(0), com(1), com(2)),
                          Inertia(i(0, 0), i(1, 1), i(2, 2), i(0, 1), i(0, 2), i(1, 2)));
  }
};

bool Loader::check_inertias(const urdf::ModelInterface& model) {
  for (const auto& [name, link] : model.links_) {
    if (!link->inertial) continue;
    const urdf::Inertial& in = *link->inertial;
    const double values[] = {in.mass, in.ixx, in.ixy, in.ixz, in.iyy, in.iyz, in.izz};
    bool all_finite = true;
    for (double v : values) all_finite = all_finite && finite(v);
    if (!all_finite) {
      error(at_link(name), "link '" + name + "': mass or inertia is not a finite number");
      continue;
    }
    if (in.mass < 0) {
      std::ostringstream text;
      text << "link '" << name << "': negative mass " << in.mass << " kg";
      error(at_link(name), text.str());
      continue;
    }
    if (in.mass == 0) continue;  // treated as a massless link, judged when bodies are formed
    Eigen::Matrix3d inertia;
    inertia << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    const Eigen::Vector3d moments = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(inertia).eigenvalues();
    std::ostringstream text;
    text << moments(0) << ", " << moments(1) << ", " << moments(2);
    // Relative tolerance: moments computed from shapes and printed with a few digits are not exact.
    const double scale = std::max(1e-300, moments.cwiseAbs().maxCoeff());
    if (moments(0) <= 1e-9 * scale) {
      error(at_link(name),
            "link '" + name + "': inertia is not positive definite (principal moments " + text.str() + " kg m^2)");
    } else if (moments(0) + moments(1) < moments(2) * (1 - 1e-6)) {
      error(at_link(name), "link '" + name + "': inertia violates the triangle inequality (principal moments " +
                               text.str() + " kg m^2: the two smaller sum to less than the largest)");
    }
  }
  return errors_ == 0;
}

Visual make_visual(const urdf::Geometry& geometry, const urdf::Pose& origin) {
  Visual v;
  v.pose_link_visual = to_transform(origin);
  switch (geometry.type) {
    case urdf::Geometry::BOX: {
      const auto& box = static_cast<const urdf::Box&>(geometry);
      v.shape = Visual::Shape::Box;
      v.size_m = Vec3(box.dim.x, box.dim.y, box.dim.z);
      break;
    }
    case urdf::Geometry::CYLINDER: {
      const auto& cylinder = static_cast<const urdf::Cylinder&>(geometry);
      v.shape = Visual::Shape::Cylinder;
      v.size_m = Vec3(cylinder.radius, cylinder.radius, cylinder.length);
      break;
    }
    default: {  // sphere; meshes were refused by the XML pass
      const auto& sphere = static_cast<const urdf::Sphere&>(geometry);
      v.shape = Visual::Shape::Sphere;
      v.size_m = Vec3(sphere.radius, sphere.radius, sphere.radius);
      break;
    }
  }
  return v;
}

// A rotation whose `axis_index` axis (0 x, 2 z) is `axis`: mobilizer frames are turned so that a Pin's
// z or a Slider's x is the URDF joint axis.
Rotation axis_frame(const Vec3& axis, int axis_index) {
  const UnitVec3 a(axis);
  if (axis_index == 2) {
    if ((a - UnitVec3(SimTK::ZAxis)).norm() < 1e-12) return Rotation();
    return Rotation(a, SimTK::ZAxis);
  }
  if ((a - UnitVec3(SimTK::XAxis)).norm() < 1e-12) return Rotation();
  return Rotation(a, SimTK::XAxis);
}

bool Loader::build(const urdf::ModelInterface& model, RobotModel& robot) {
  const urdf::LinkConstSharedPtr root = model.getRoot();
  robot.name = model.getName();
  robot.file = path_;
  robot.root_link = root->name;
  const bool root_is_ground = root->name == kWorldLink && !root->inertial;

  // Links depth first, children in the order of their joints in the file (so a chain's joints are
  // listed together, parents first); each link belongs to the body of its nearest ancestor (itself
  // included) reached by a moving joint, or to the root's.
  std::vector<urdf::LinkConstSharedPtr> order;
  std::vector<urdf::LinkConstSharedPtr> pending{root};
  while (!pending.empty()) {
    const urdf::LinkConstSharedPtr link = pending.back();
    pending.pop_back();
    order.push_back(link);
    std::vector<urdf::LinkConstSharedPtr> children(link->child_links.begin(), link->child_links.end());
    auto row = [this](const urdf::LinkConstSharedPtr& l) { return index_.joint_place.at(l->parent_joint->name).row; };
    std::sort(children.begin(), children.end(), [&](const auto& a, const auto& b) { return row(a) > row(b); });
    pending.insert(pending.end(), children.begin(), children.end());
  }

  std::map<std::string, std::string> body_link_of;     // link -> the link whose frame is its body's frame
  std::map<std::string, Transform> pose_body_link_of;  // link frame in that body's frame
  std::map<std::string, MassSum> body_mass;            // body link -> merged mass
  std::map<std::string, std::vector<std::string>> merged_into;
  for (const auto& link : order) {
    const urdf::JointConstSharedPtr& pj = link->parent_joint;
    if (link == root) {
      body_link_of[link->name] = link->name;
      pose_body_link_of[link->name] = root_is_ground ? options_.pose_ground_root : Transform();
    } else if (pj->type != urdf::Joint::FIXED) {
      body_link_of[link->name] = link->name;
      pose_body_link_of[link->name] = Transform();
    } else {
      const std::string& parent = link->getParent()->name;
      body_link_of[link->name] = body_link_of[parent];
      pose_body_link_of[link->name] = pose_body_link_of[parent] * to_transform(pj->parent_to_joint_origin_transform);
      merged_into[body_link_of[parent]].push_back(link->name);
    }
    MassSum& sum = body_mass[body_link_of[link->name]];
    if (link->inertial && link->inertial->mass > 0) sum.add(*link->inertial, pose_body_link_of[link->name]);
  }

  // Everything that can be refused is refused before the first body is added to the system.
  for (const auto& link : order) {
    if (link == root) continue;
    const urdf::Joint& joint = *link->parent_joint;
    const Vec3 axis(joint.axis.x, joint.axis.y, joint.axis.z);
    if (joint.type != urdf::Joint::FIXED && joint.type != urdf::Joint::FLOATING && !(axis.norm() > 1e-9))
      error(at_joint(joint.name), "joint '" + joint.name + "' has a zero or invalid axis");
    if ((joint.type == urdf::Joint::REVOLUTE || joint.type == urdf::Joint::PRISMATIC) && joint.limits) {
      const double lower = joint.limits->lower, upper = joint.limits->upper;
      if (!(finite(lower) && finite(upper) && lower <= upper)) {
        std::ostringstream text;
        text << "joint '" << joint.name << "': lower limit " << lower << " is not below the upper limit " << upper;
        error(at_joint(joint.name), text.str());
      }
    }
    if (body_link_of[link->name] != link->name) continue;
    if (body_mass[link->name].mass_kg <= 0) {
      std::string members;
      for (const std::string& m : merged_into[link->name]) members += (members.empty() ? " '" : ", '") + m + "'";
      error(at_link(link->name),
            "link '" + link->name + "' has no mass: the body moved by joint '" + joint.name +
                "' needs an <inertial> with positive mass" +
                (members.empty() ? std::string() : " (on it or on links fixed to it:" + members + ")"));
    }
  }
  if (errors_ > 0) return false;

  std::map<std::string, SimTK::MobilizedBodyIndex> body_index;
  for (const auto& link : order) {
    const std::string& body_link = body_link_of[link->name];
    Link out;
    out.name = link->name;
    out.pose_body_link = pose_body_link_of[link->name];
    if (link->inertial && link->inertial->mass > 0) out.mass_kg = link->inertial->mass;
    for (const auto& visual : link->visual_array) {
      if (!visual || !visual->geometry) continue;
      Visual v = make_visual(*visual->geometry, visual->origin);
      if (visual->material) {
        const urdf::Color& c = visual->material->color;
        v.rgba = SimTK::Vec4(c.r, c.g, c.b, c.a);
      }
      out.visuals.push_back(v);
    }
    for (const auto& collision : link->collision_array) {
      if (collision && collision->geometry)
        out.collisions.push_back(make_visual(*collision->geometry, collision->origin));
    }

    if (body_link != link->name) {  // merged by a fixed joint
      out.body = body_index.at(body_link);
    } else if (link == root) {
      if (root_is_ground) {
        out.body = SimTK::GroundIndex;
      } else {
        MobilizedBody::Weld weld(matter_.updGround(), options_.pose_ground_root,
                                 SimTK::Body::Rigid(body_mass[body_link].properties()), Transform());
        out.body = weld.getMobilizedBodyIndex();
      }
    } else {
      Joint joint;
      if (!add_mobilizer(*link->parent_joint, body_mass[body_link].properties(),
                         body_index.at(body_link_of[link->getParent()->name]),
                         pose_body_link_of[link->getParent()->name], joint))
        return false;
      joint.parent_link = link->getParent()->name;
      joint.child_link = link->name;
      out.body = joint.body;
      robot.joints.push_back(std::move(joint));
    }
    body_index[link->name] = out.body;
    if (out.body != SimTK::GroundIndex) robot.total_mass_kg += out.mass_kg;
    robot.links.push_back(std::move(out));
  }
  return errors_ == 0;
}

bool Loader::add_mobilizer(const urdf::Joint& uj, const MassProperties& mass, SimTK::MobilizedBodyIndex parent,
                           const Transform& pose_parentbody_parentlink, Joint& joint) {
  MobilizedBody& parent_body = matter_.updMobilizedBody(parent);
  const Transform pose_parentbody_joint =
      pose_parentbody_parentlink * to_transform(uj.parent_to_joint_origin_transform);
  const Vec3 axis(uj.axis.x, uj.axis.y, uj.axis.z);
  const SimTK::Body::Rigid body(mass);
  joint.name = uj.name;
  if (uj.limits) {
    joint.velocity_limit = uj.limits->velocity;
    joint.effort_limit = uj.limits->effort;
  }
  const bool has_range = (uj.type == urdf::Joint::REVOLUTE || uj.type == urdf::Joint::PRISMATIC) && uj.limits;
  if (has_range && uj.limits->lower < uj.limits->upper) {
    joint.limited = true;
    joint.lower = uj.limits->lower;
    joint.upper = uj.limits->upper;
  } else if (has_range) {
    diag_.warning(at_joint(uj.name), "joint '" + uj.name + "' has equal lower and upper limits: left unlimited");
  }
  // Start inside the limits rather than pushed out of a stop at t = 0.
  const double start = joint.limited ? std::min(std::max(0.0, joint.lower), joint.upper) : 0.0;

  // The child link's frame is its body's frame and coincides with the joint frame at q = 0; both
  // mobilizer frames are the joint frame turned so that the mobilizer's own axis is the URDF axis.
  MobilizedBody mobod;
  switch (uj.type) {
    case urdf::Joint::REVOLUTE:
    case urdf::Joint::CONTINUOUS: {
      const Transform rotation_joint_mobilizer(axis_frame(axis, 2));
      MobilizedBody::Pin pin(parent_body, pose_parentbody_joint * rotation_joint_mobilizer, body,
                             rotation_joint_mobilizer);
      if (start != 0) pin.setDefaultAngle(start);
      joint.type = uj.type == urdf::Joint::REVOLUTE ? Joint::Type::Revolute : Joint::Type::Continuous;
      mobod = pin;
      break;
    }
    case urdf::Joint::PRISMATIC: {
      const Transform rotation_joint_mobilizer(axis_frame(axis, 0));
      MobilizedBody::Slider slider(parent_body, pose_parentbody_joint * rotation_joint_mobilizer, body,
                                   rotation_joint_mobilizer);
      if (start != 0) slider.setDefaultLength(start);
      joint.type = Joint::Type::Prismatic;
      mobod = slider;
      break;
    }
    case urdf::Joint::PLANAR: {
      const Transform rotation_joint_mobilizer(axis_frame(axis, 2));
      MobilizedBody::Planar planar(parent_body, pose_parentbody_joint * rotation_joint_mobilizer, body,
                                   rotation_joint_mobilizer);
      joint.type = Joint::Type::Planar;
      joint.nq = joint.nu = 3;
      mobod = planar;
      break;
    }
    case urdf::Joint::FLOATING: {
      MobilizedBody::Free free(parent_body, pose_parentbody_joint, body, Transform());
      joint.type = Joint::Type::Floating;
      joint.nq = 7;
      joint.nu = 6;
      mobod = free;
      break;
    }
    default: error(at_joint(uj.name), "joint '" + uj.name + "': unsupported joint type"); return false;
  }
  if (joint.limited) {
    SimTK::Force::MobilityLinearStop(forces_, mobod, SimTK::MobilizerQIndex(0), options_.stop_stiffness,
                                     options_.stop_dissipation, joint.lower, joint.upper);
  }
  joint.body = mobod.getMobilizedBodyIndex();
  return true;
}

std::optional<RobotModel> Loader::run() {
  if (!read_text()) return std::nullopt;
  if (!check_structure()) return std::nullopt;
  const urdf::ModelInterfaceSharedPtr model = parse_values();
  if (!model || errors_ > 0) return std::nullopt;
  if (!check_inertias(*model)) return std::nullopt;
  RobotModel robot;
  try {
    if (!build(*model, robot)) return std::nullopt;
  } catch (const std::exception& e) {  // Simbody refusing a value the checks let through
    error(at(0), std::string("robot model cannot be built: ") + e.what());
    return std::nullopt;
  }
  return robot;
}

}  // namespace

std::optional<RobotModel> load_urdf(const std::string& path, SimTK::SimbodyMatterSubsystem& matter,
                                    SimTK::GeneralForceSubsystem& forces, const UrdfOptions& options,
                                    reasoner::Diagnostics& diag) {
  return Loader(path, matter, forces, options, diag).run();
}

}  // namespace restock::simulator::model
