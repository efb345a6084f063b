// Reading a Gazebo SDF model (tinyxml2) into the robot model the URDF importer builds items
// from: one <model>, its links (poses in the model frame), geometry, inertials, fixed joints.
#include "catalog/urdf_import.hpp"
#include "catalog/xml_fields.hpp"

#include <tinyxml2.h>

#include <cmath>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace deepbin {
namespace {

using tinyxml2::XMLElement;

using xml::failIn;

/// The numbers of an element's text (SDF keeps values in text, not attributes).
std::vector<double> numbersOf(const fs::path& sdf, const std::string& where, const XMLElement* element,
                              std::size_t count, bool allow_non_finite = false) {
  const std::string field = "<" + std::string(element->Name()) + ">";
  return xml::parseNumbers(sdf, where, field, element->GetText(), count, count, allow_non_finite);
}

double positiveChild(const fs::path& sdf, const std::string& where, const XMLElement* parent, const char* name) {
  const XMLElement* element = parent->FirstChildElement(name);
  if (!element) failIn(sdf, where, "<" + std::string(parent->Name()) + "> has no <" + name + ">");
  const double value = numbersOf(sdf, where, element, 1)[0];
  if (!(value > 0.0)) failIn(sdf, where, "field <" + std::string(name) + "> must be positive");
  return value;
}

/// <pose>x y z roll pitch yaw</pose> of `parent`, identity when absent; a pose relative_to
/// another frame is refused (only the SDF 1.4-1.6 conventions are read).
Eigen::Isometry3d poseOf(const fs::path& sdf, const std::string& where, const XMLElement* parent) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  const XMLElement* element = parent->FirstChildElement("pose");
  if (!element) return pose;
  if (element->Attribute("relative_to") || element->Attribute("frame")) {
    failIn(sdf, where, "a <pose> relative to another frame is not imported");
  }
  const auto v = numbersOf(sdf, where, element, 6);
  pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  pose.linear() = (Eigen::AngleAxisd(v[5], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(v[4], Eigen::Vector3d::UnitY()) *
                   Eigen::AngleAxisd(v[3], Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  return pose;
}

UrdfGeometry geometryOf(const fs::path& sdf, const std::string& where, const XMLElement* owner,
                        const Eigen::Isometry3d& link_pose) {
  UrdfGeometry geometry;
  geometry.origin = link_pose * poseOf(sdf, where, owner);
  const XMLElement* element = owner->FirstChildElement("geometry");
  if (!element) failIn(sdf, where, "has no <geometry>");
  const XMLElement* shape = element->FirstChildElement();
  if (!shape) failIn(sdf, where, "<geometry> is empty");
  const std::string kind = shape->Name();
  if (kind == "mesh") {
    geometry.kind = UrdfGeometry::Kind::Mesh;
    const XMLElement* uri = shape->FirstChildElement("uri");
    if (!uri || !uri->GetText()) failIn(sdf, where, "<mesh> has no <uri>");
    std::string text = uri->GetText();
    text.erase(0, text.find_first_not_of(" \t\r\n"));
    text.erase(text.find_last_not_of(" \t\r\n") + 1);
    geometry.mesh_filename = text;
    if (const XMLElement* scale = shape->FirstChildElement("scale")) {
      const auto s = numbersOf(sdf, where, scale, 3);
      geometry.mesh_scale = Eigen::Vector3d(s[0], s[1], s[2]);
      if ((geometry.mesh_scale.array() <= 0.0).any()) failIn(sdf, where, "field <scale> must be positive");
    }
    resolveMeshFilename(sdf, geometry);
  } else if (kind == "box") {
    geometry.kind = UrdfGeometry::Kind::Box;
    const XMLElement* size = shape->FirstChildElement("size");
    if (!size) failIn(sdf, where, "<box> has no <size>");
    const auto s = numbersOf(sdf, where, size, 3);
    geometry.box_size_m = Eigen::Vector3d(s[0], s[1], s[2]);
    if ((geometry.box_size_m.array() <= 0.0).any()) failIn(sdf, where, "field <size> must be positive");
  } else if (kind == "cylinder") {
    geometry.kind = UrdfGeometry::Kind::Cylinder;
    geometry.radius_m = positiveChild(sdf, where, shape, "radius");
    geometry.length_m = positiveChild(sdf, where, shape, "length");
  } else if (kind == "sphere") {
    geometry.kind = UrdfGeometry::Kind::Sphere;
    geometry.radius_m = positiveChild(sdf, where, shape, "radius");
  } else {
    failIn(sdf, where, "unsupported geometry <" + kind + "> (expected mesh, box, cylinder or sphere)");
  }
  if (const XMLElement* material = owner->FirstChildElement("material")) {
    const XMLElement* color = material->FirstChildElement("diffuse");
    if (!color) color = material->FirstChildElement("ambient");
    if (color) {
      const auto rgba = numbersOf(sdf, where, color, 4);
      geometry.color_rgb = Eigen::Vector3f(static_cast<float>(rgba[0]), static_cast<float>(rgba[1]),
                                           static_cast<float>(rgba[2]));
    }
  }
  return geometry;
}

}  // namespace

UrdfRobot readSdf(const fs::path& file) {
  if (!fs::is_regular_file(file)) failIn(file, "", "SDF file does not exist");
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(file.string().c_str()) != tinyxml2::XML_SUCCESS) {
    failIn(file, "", std::string("cannot parse SDF (malformed XML): ") + doc.ErrorStr());
  }
  const XMLElement* root = doc.RootElement();
  if (!root || std::string(root->Name()) != "sdf") failIn(file, "", "the root element is not <sdf>");
  int models = 0;
  for (const XMLElement* m = root->FirstChildElement("model"); m; m = m->NextSiblingElement("model")) ++models;
  if (models != 1) failIn(file, "", "not a single item: " + std::to_string(models) + " <model> elements");
  const XMLElement* model = root->FirstChildElement("model");
  if (model->FirstChildElement("model")) failIn(file, "", "nested <model>s are not imported");
  if (model->FirstChildElement("include")) failIn(file, "", "<include> is not imported");
  const Eigen::Isometry3d model_pose = poseOf(file, "<model>", model);

  UrdfRobot robot;
  robot.file = file;
  robot.name = model->Attribute("name") ? model->Attribute("name") : "";
  std::set<std::string> names;
  for (const XMLElement* l = model->FirstChildElement("link"); l; l = l->NextSiblingElement("link")) {
    UrdfLink link;
    link.name = l->Attribute("name") ? l->Attribute("name") : "#" + std::to_string(robot.links.size());
    const std::string where = "link '" + link.name + "'";
    if (!names.insert(link.name).second) failIn(file, where, "two links have this name");
    const Eigen::Isometry3d link_pose = model_pose * poseOf(file, where, l);
    if (const XMLElement* inertial = l->FirstChildElement("inertial")) {
      UrdfInertial in;
      in.origin = link_pose * poseOf(file, where + " <inertial>", inertial);
      const XMLElement* mass = inertial->FirstChildElement("mass");
      if (!mass) failIn(file, where, "<inertial> has no <mass>");
      in.mass_kg = numbersOf(file, where, mass, 1, true)[0];
      if (const XMLElement* inertia = inertial->FirstChildElement("inertia")) {
        const auto moment = [&](const char* name) {
          const XMLElement* e = inertia->FirstChildElement(name);
          return e ? numbersOf(file, where, e, 1, true)[0] : 0.0;
        };
        Eigen::Matrix3d tensor;
        tensor << moment("ixx"), moment("ixy"), moment("ixz"), moment("ixy"), moment("iyy"), moment("iyz"),
            moment("ixz"), moment("iyz"), moment("izz");
        in.inertia = tensor;
      }
      link.inertial = in;
    }
    int index = 0;
    for (const XMLElement* v = l->FirstChildElement("visual"); v; v = v->NextSiblingElement("visual")) {
      link.visuals.push_back(geometryOf(file, where + " <visual> " + std::to_string(index++), v, link_pose));
    }
    index = 0;
    for (const XMLElement* c = l->FirstChildElement("collision"); c; c = c->NextSiblingElement("collision")) {
      const std::string at = where + " <collision> " + std::to_string(index++);
      link.collisions.push_back(geometryOf(file, at, c, link_pose));
      // <surface><friction><ode><mu>: the Coulomb friction (the first one given).
      const XMLElement* mu = c->FirstChildElement("surface");
      for (const char* step : {"friction", "ode", "mu"}) mu = mu ? mu->FirstChildElement(step) : nullptr;
      if (mu && !link.lateral_friction) {
        const double value = numbersOf(file, at, mu, 1)[0];
        if (value < 0.0) failIn(file, at, "field <mu> must be >= 0");
        link.lateral_friction = value;
      }
    }
    robot.links.push_back(std::move(link));
  }
  // Poses are already in the model frame: the joints only say which links are one body.
  for (const XMLElement* j = model->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    UrdfJoint joint;
    joint.name = j->Attribute("name") ? j->Attribute("name") : "";
    joint.type = j->Attribute("type") ? j->Attribute("type") : "";
    const std::string where = "joint '" + joint.name + "'";
    const XMLElement* parent = j->FirstChildElement("parent");
    const XMLElement* child = j->FirstChildElement("child");
    if (!parent || !parent->GetText() || !child || !child->GetText()) failIn(file, where, "needs <parent> and <child>");
    joint.parent = parent->GetText();
    joint.child = child->GetText();
    if (joint.parent == "world") failIn(file, where, "not a single free item: the model is fixed to the world");
    robot.joints.push_back(std::move(joint));
  }
  if (robot.links.empty()) failIn(file, "", "the <model> has no <link>");
  return robot;
}

}  // namespace deepbin
