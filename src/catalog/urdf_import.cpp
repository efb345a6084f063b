// URDF import: parsing (tinyxml2) links, inertials, visual/collision geometry, materials,
// pybullet's <contact> and fixed joints; composing the links into one rigid item with its
// convex parts, visual mesh, mass properties (URDF where plausible, else density).
#include "catalog/urdf_import.hpp"

#include "catalog/mesh_loading.hpp"
#include "catalog/primitive_parts.hpp"
#include "catalog/xml_fields.hpp"

#include <tinyxml2.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace deepbin {
namespace xml {

void failIn(const fs::path& file, const std::string& where, const std::string& problem) {
  throw CatalogError(file.string() + ": " + (where.empty() ? "" : where + ": ") + problem);
}

/// The numbers of an attribute's text; `allow_non_finite` lets "nan" and "inf" through
/// (a mass that is not finite falls back to density instead of failing the item).
std::vector<double> parseNumbers(const fs::path& urdf, const std::string& where, const std::string& field,
                                 const char* text, std::size_t min_count, std::size_t max_count,
                                 bool allow_non_finite) {
  if (!text) failIn(urdf, where, "field " + field + " has no value");
  std::istringstream in(text);
  std::vector<double> values;
  std::string token;
  while (in >> token) {
    char* end = nullptr;
    const double value = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0' || (!allow_non_finite && !std::isfinite(value))) {
      failIn(urdf, where, "field " + field + " has a value that is not a finite number: '" + token + "'");
    }
    values.push_back(value);
  }
  if (values.size() < min_count || values.size() > max_count) {
    failIn(urdf, where,
           "field " + field + " needs " + std::to_string(min_count) +
               (min_count == max_count ? "" : "-" + std::to_string(max_count)) + " numbers, got '" + text + "'");
  }
  return values;
}

}  // namespace xml

namespace {

using tinyxml2::XMLElement;

using xml::failIn;
using xml::parseNumbers;

std::string number(double value) {
  std::ostringstream out;
  out.precision(6);
  out << value;
  return out.str();
}


double parsePositive(const fs::path& urdf, const std::string& where, const XMLElement* element, const char* attribute) {
  const std::string field = "<" + std::string(element->Name()) + " " + attribute + ">";
  const double value = parseNumbers(urdf, where, field, element->Attribute(attribute), 1, 1)[0];
  if (!(value > 0.0)) failIn(urdf, where, "field " + field + " must be positive, got " + number(value));
  return value;
}

/// <origin xyz rpy> of `parent` (identity when absent); rpy is roll about x, then pitch
/// about y, then yaw about z, all about fixed axes: R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Isometry3d parseOrigin(const fs::path& urdf, const std::string& where, const XMLElement* parent) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  const XMLElement* origin = parent->FirstChildElement("origin");
  if (!origin) return pose;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero(), rpy = Eigen::Vector3d::Zero();
  if (origin->Attribute("xyz")) {
    const auto v = parseNumbers(urdf, where, "<origin xyz>", origin->Attribute("xyz"), 3, 3);
    xyz = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (origin->Attribute("rpy")) {
    const auto v = parseNumbers(urdf, where, "<origin rpy>", origin->Attribute("rpy"), 3, 3);
    rpy = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  pose.translation() = xyz;
  if (!rpy.isZero(0.0)) {
    pose.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                     Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                     Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                        .toRotationMatrix();
  }
  return pose;
}

std::optional<Eigen::Vector3f> parseColor(const fs::path& urdf, const std::string& where, const XMLElement* material,
                                          const std::map<std::string, Eigen::Vector3f>& named) {
  if (!material) return std::nullopt;
  if (const XMLElement* color = material->FirstChildElement("color")) {
    const auto rgba = parseNumbers(urdf, where, "<color rgba>", color->Attribute("rgba"), 3, 4);
    return Eigen::Vector3f(static_cast<float>(rgba[0]), static_cast<float>(rgba[1]), static_cast<float>(rgba[2]));
  }
  const char* name = material->Attribute("name");
  if (name && named.count(name)) return named.at(name);
  return std::nullopt;
}

bool startsWith(const std::string& text, const std::string& prefix) { return text.rfind(prefix, 0) == 0; }

/// Candidate files for a mesh filename: relative to the URDF's folder; package://pkg/rest
/// and model://pkg/rest below a folder named pkg among the URDF's ancestors, else below the
/// URDF's folder or one of its ancestors; file:///abs and absolute paths as they are.
void resolveMesh(const fs::path& urdf, UrdfGeometry& geometry) {
  const std::string& filename = geometry.mesh_filename;
  const fs::path dir = urdf.parent_path().empty() ? fs::path(".") : urdf.parent_path();
  std::vector<fs::path> candidates;
  std::string package_prefix;
  if (startsWith(filename, "package://")) package_prefix = "package://";
  if (startsWith(filename, "model://")) package_prefix = "model://";
  if (!package_prefix.empty()) {
    const std::string rest = filename.substr(package_prefix.size());
    const std::size_t slash = rest.find('/');
    const std::string package = rest.substr(0, slash);
    const fs::path inside = slash == std::string::npos ? fs::path() : fs::path(rest.substr(slash + 1));
    std::vector<fs::path> ancestors;
    fs::path d = fs::absolute(dir).lexically_normal();
    for (int level = 0; level < 8 && !d.empty(); ++level) {
      ancestors.push_back(d);
      if (d == d.parent_path()) break;
      d = d.parent_path();
    }
    for (const auto& a : ancestors) {
      if (a.filename() == package) candidates.push_back(a / inside);
    }
    for (std::size_t i = 0; i < ancestors.size() && i < 3; ++i) candidates.push_back(ancestors[i] / inside);
  } else if (startsWith(filename, "file://")) {
    candidates.push_back(fs::path(filename.substr(7)));
  } else if (fs::path(filename).is_absolute()) {
    candidates.push_back(fs::path(filename));
  } else {
    candidates.push_back(dir / filename);
  }
  geometry.mesh_candidates = candidates;
  for (const auto& candidate : candidates) {
    std::error_code ec;
    if (!candidate.empty() && fs::is_regular_file(candidate, ec)) {
      geometry.mesh_file = candidate.lexically_normal();
      return;
    }
  }
}

UrdfGeometry parseGeometry(const fs::path& urdf, const std::string& where, const XMLElement* owner,
                           const std::map<std::string, Eigen::Vector3f>& materials) {
  UrdfGeometry geometry;
  geometry.origin = parseOrigin(urdf, where, owner);
  const XMLElement* element = owner->FirstChildElement("geometry");
  if (!element) failIn(urdf, where, "has no <geometry>");
  const XMLElement* shape = element->FirstChildElement();
  if (!shape) failIn(urdf, where, "<geometry> is empty (expected mesh, box, cylinder or sphere)");
  const std::string kind = shape->Name();
  if (kind == "mesh") {
    geometry.kind = UrdfGeometry::Kind::Mesh;
    const char* filename = shape->Attribute("filename");
    if (!filename || !*filename) failIn(urdf, where, "<mesh> has no filename");
    geometry.mesh_filename = filename;
    if (shape->Attribute("scale")) {
      const auto s = parseNumbers(urdf, where, "<mesh scale>", shape->Attribute("scale"), 1, 3);
      if (s.size() == 2) failIn(urdf, where, "field <mesh scale> needs 1 or 3 numbers, got '" +
                                                 std::string(shape->Attribute("scale")) + "'");
      geometry.mesh_scale = s.size() == 3 ? Eigen::Vector3d(s[0], s[1], s[2]) : Eigen::Vector3d::Constant(s[0]);
      if ((geometry.mesh_scale.array() <= 0.0).any()) {
        failIn(urdf, where, "field <mesh scale> must be positive, got '" + std::string(shape->Attribute("scale")) + "'");
      }
    }
    resolveMesh(urdf, geometry);
  } else if (kind == "box") {
    geometry.kind = UrdfGeometry::Kind::Box;
    const auto s = parseNumbers(urdf, where, "<box size>", shape->Attribute("size"), 3, 3);
    geometry.box_size_m = Eigen::Vector3d(s[0], s[1], s[2]);
    if ((geometry.box_size_m.array() <= 0.0).any()) {
      failIn(urdf, where, "field <box size> must be positive, got '" + std::string(shape->Attribute("size")) + "'");
    }
  } else if (kind == "cylinder") {
    geometry.kind = UrdfGeometry::Kind::Cylinder;
    geometry.radius_m = parsePositive(urdf, where, shape, "radius");
    geometry.length_m = parsePositive(urdf, where, shape, "length");
  } else if (kind == "sphere") {
    geometry.kind = UrdfGeometry::Kind::Sphere;
    geometry.radius_m = parsePositive(urdf, where, shape, "radius");
  } else {
    failIn(urdf, where, "unsupported geometry <" + kind + "> (expected mesh, box, cylinder or sphere)");
  }
  geometry.color_rgb = parseColor(urdf, where, owner->FirstChildElement("material"), materials);
  return geometry;
}

UrdfLink parseLink(const fs::path& urdf, const XMLElement* element,
                   const std::map<std::string, Eigen::Vector3f>& materials) {
  UrdfLink link;
  const char* name = element->Attribute("name");
  link.name = name ? name : "";
  const std::string where = "link '" + link.name + "'";
  if (const XMLElement* inertial = element->FirstChildElement("inertial")) {
    UrdfInertial in;
    in.origin = parseOrigin(urdf, where + " <inertial>", inertial);
    const XMLElement* mass = inertial->FirstChildElement("mass");
    if (!mass) failIn(urdf, where, "<inertial> has no <mass>");
    in.mass_kg = parseNumbers(urdf, where, "<mass value>", mass->Attribute("value"), 1, 1, true)[0];
    if (const XMLElement* inertia = inertial->FirstChildElement("inertia")) {
      const auto moment = [&](const char* attribute) {
        const char* text = inertia->Attribute(attribute);
        return text ? parseNumbers(urdf, where, "<inertia " + std::string(attribute) + ">", text, 1, 1, true)[0] : 0.0;
      };
      Eigen::Matrix3d tensor;
      const double ixx = moment("ixx"), iyy = moment("iyy"), izz = moment("izz");
      const double ixy = moment("ixy"), ixz = moment("ixz"), iyz = moment("iyz");
      tensor << ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz;
      in.inertia = tensor;
    }
    link.inertial = in;
  }
  int index = 0;
  for (const XMLElement* visual = element->FirstChildElement("visual"); visual;
       visual = visual->NextSiblingElement("visual")) {
    link.visuals.push_back(parseGeometry(urdf, where + " <visual> " + std::to_string(index++), visual, materials));
  }
  index = 0;
  for (const XMLElement* collision = element->FirstChildElement("collision"); collision;
       collision = collision->NextSiblingElement("collision")) {
    link.collisions.push_back(
        parseGeometry(urdf, where + " <collision> " + std::to_string(index++), collision, materials));
  }
  if (const XMLElement* contact = element->FirstChildElement("contact")) {
    if (const XMLElement* friction = contact->FirstChildElement("lateral_friction")) {
      const double value =
          parseNumbers(urdf, where, "<lateral_friction value>", friction->Attribute("value"), 1, 1)[0];
      if (value < 0.0) failIn(urdf, where, "field <lateral_friction value> must be >= 0, got " + number(value));
      link.lateral_friction = value;
    }
  }
  return link;
}

std::string describe(const Eigen::Matrix3d& m) {
  std::ostringstream out;
  out.precision(4);
  out << "ixx " << m(0, 0) << " iyy " << m(1, 1) << " izz " << m(2, 2) << " ixy " << m(0, 1) << " ixz " << m(0, 2)
      << " iyz " << m(1, 2);
  return out.str();
}

/// Empty when `inertia` (about `center`, item axes) can belong to a body of `mass_kg`
/// spanning `points`; else why not. A body's moment about any axis through a point is at
/// most mass x (largest distance of its matter from that point)^2.
std::string inertiaProblem(double mass_kg, const Eigen::Matrix3d& inertia, const Eigen::Vector3d& center,
                           const std::vector<Eigen::Vector3d>& points) {
  if (!inertia.allFinite()) return "not finite";
  const Eigen::Vector3d moments = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(inertia).eigenvalues();  // ascending
  if (!(moments[0] > 0.0)) return "not positive definite (principal moments " + number(moments[0]) + ", " +
                                  number(moments[1]) + ", " + number(moments[2]) + ")";
  if (moments[0] + moments[1] < moments[2] * (1.0 - 1e-6)) {
    return "violates the triangle inequality (principal moments " + number(moments[0]) + " + " + number(moments[1]) +
           " < " + number(moments[2]) + ")";
  }
  double reach_sq = 0.0;
  for (const auto& p : points) reach_sq = std::max(reach_sq, (p - center).squaredNorm());
  if (!points.empty() && moments[2] > mass_kg * reach_sq * (1.0 + 1e-6)) {
    return "too large for the geometry (largest principal moment " + number(moments[2]) + " > mass x reach^2 = " +
           number(mass_kg * reach_sq) + " kg m^2)";
  }
  return "";
}

}  // namespace

UrdfRobot readUrdf(const fs::path& file) {
  if (!fs::is_regular_file(file)) failIn(file, "", "URDF file does not exist");
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(file.string().c_str()) != tinyxml2::XML_SUCCESS) {
    failIn(file, "", std::string("cannot parse URDF (malformed XML): ") + doc.ErrorStr());
  }
  const XMLElement* root = doc.RootElement();
  if (!root) failIn(file, "", "URDF has no root element");
  if (std::string(root->Name()) != "robot") {
    failIn(file, "", "the root element is <" + std::string(root->Name()) + ">, expected <robot>");
  }
  int robots = 0;
  for (const XMLElement* e = doc.FirstChildElement(); e; e = e->NextSiblingElement()) {
    robots += std::string(e->Name()) == "robot" ? 1 : 0;
  }
  for (const XMLElement* e = root->FirstChildElement("robot"); e; e = e->NextSiblingElement("robot")) ++robots;
  if (robots > 1) {
    failIn(file, "", "not a single item: " + std::to_string(robots) + " <robot> elements (one object per URDF)");
  }
  UrdfRobot robot;
  robot.file = file;
  robot.name = root->Attribute("name") ? root->Attribute("name") : "";
  std::map<std::string, Eigen::Vector3f> materials;
  for (const XMLElement* m = root->FirstChildElement("material"); m; m = m->NextSiblingElement("material")) {
    const char* name = m->Attribute("name");
    const auto color = parseColor(file, "<material>", m, {});
    if (name && color) materials[name] = *color;
  }
  std::set<std::string> link_names;
  for (const XMLElement* l = root->FirstChildElement("link"); l; l = l->NextSiblingElement("link")) {
    UrdfLink link = parseLink(file, l, materials);
    // Unnamed links (no joint can name them) are accepted as the single-link files of old.
    if (link.name.empty()) link.name = "#" + std::to_string(robot.links.size());
    if (!link_names.insert(link.name).second) failIn(file, "link '" + link.name + "'", "two links have this name");
    robot.links.push_back(std::move(link));
  }
  for (const XMLElement* j = root->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    UrdfJoint joint;
    joint.name = j->Attribute("name") ? j->Attribute("name") : "";
    joint.type = j->Attribute("type") ? j->Attribute("type") : "";
    const std::string where = "joint '" + joint.name + "'";
    const XMLElement* parent = j->FirstChildElement("parent");
    const XMLElement* child = j->FirstChildElement("child");
    if (!parent || !parent->Attribute("link")) failIn(file, where, "has no <parent link>");
    if (!child || !child->Attribute("link")) failIn(file, where, "has no <child link>");
    joint.parent = parent->Attribute("link");
    joint.child = child->Attribute("link");
    joint.origin = parseOrigin(file, where, j);
    robot.joints.push_back(std::move(joint));
  }
  if (robot.links.empty()) failIn(file, "", "the <robot> has no <link>");
  return robot;
}

std::vector<Eigen::Isometry3d> fixedLinkPoses(const UrdfRobot& robot) {
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < robot.links.size(); ++i) index[robot.links[i].name] = i;
  std::vector<int> parent_joint(robot.links.size(), -1);
  for (std::size_t j = 0; j < robot.joints.size(); ++j) {
    const UrdfJoint& joint = robot.joints[j];
    const std::string where = "joint '" + joint.name + "'";
    if (joint.type != "fixed") {
      failIn(robot.file, where,
             "not a single item: the joint is '" + joint.type + "' (only fixed joints join the links of one rigid item)");
    }
    if (!index.count(joint.parent)) failIn(robot.file, where, "parent link '" + joint.parent + "' does not exist");
    if (!index.count(joint.child)) failIn(robot.file, where, "child link '" + joint.child + "' does not exist");
    if (joint.parent == joint.child) failIn(robot.file, where, "joins link '" + joint.child + "' to itself");
    int& slot = parent_joint[index[joint.child]];
    if (slot >= 0) failIn(robot.file, where, "link '" + joint.child + "' already has a parent joint");
    slot = static_cast<int>(j);
  }
  std::vector<std::size_t> roots;
  for (std::size_t i = 0; i < robot.links.size(); ++i)
    if (parent_joint[i] < 0) roots.push_back(i);
  if (roots.size() > 1) {
    std::string names;
    for (std::size_t r : roots) names += (names.empty() ? "'" : ", '") + robot.links[r].name + "'";
    failIn(robot.file, "", "not a single item: the links form " + std::to_string(roots.size()) +
                               " separate bodies (unjoined links " + names + ")");
  }
  std::vector<std::vector<std::size_t>> children(robot.links.size());
  for (std::size_t i = 0; i < robot.links.size(); ++i) {
    if (parent_joint[i] >= 0) children[index[robot.joints[static_cast<std::size_t>(parent_joint[i])].parent]].push_back(i);
  }
  std::vector<Eigen::Isometry3d> poses(robot.links.size(), Eigen::Isometry3d::Identity());
  std::vector<char> placed(robot.links.size(), 0);
  std::vector<std::size_t> queue(roots.begin(), roots.end());  // breadth first from the root
  if (!roots.empty()) placed[roots.front()] = 1;
  for (std::size_t next = 0; next < queue.size(); ++next) {
    const std::size_t parent = queue[next];
    for (std::size_t child : children[parent]) {
      poses[child] = poses[parent] * robot.joints[static_cast<std::size_t>(parent_joint[child])].origin;
      placed[child] = 1;
      queue.push_back(child);
    }
  }
  for (std::size_t i = 0; i < robot.links.size(); ++i) {
    if (!placed[i]) failIn(robot.file, "link '" + robot.links[i].name + "'", "its joints form a cycle");
  }
  return poses;
}

std::vector<fs::path> referencedMeshFiles(const UrdfRobot& robot) {
  std::vector<fs::path> files;
  for (const auto& link : robot.links) {
    for (const auto* list : {&link.visuals, &link.collisions}) {
      for (const auto& g : *list) {
        if (g.kind != UrdfGeometry::Kind::Mesh || g.mesh_file.empty()) continue;
        std::error_code ec;
        const fs::path canonical = fs::weakly_canonical(g.mesh_file, ec);
        const fs::path file = ec ? g.mesh_file : canonical;
        if (std::find(files.begin(), files.end(), file) == files.end()) files.push_back(file);
      }
    }
  }
  return files;
}

std::optional<double> plausibleUrdfMass(const UrdfRobot& robot, double volume_m3, const ImportOptions& options,
                                        const std::string& item_name, std::vector<std::string>& warnings) {
  if (options.mass_from != MassFrom::Urdf) return std::nullopt;
  const std::string item_where = "item '" + item_name + "'";
  const std::string fallback = ": mass from the volume " + number(volume_m3) + " m^3 and the default density " +
                               number(options.density_kg_m3) + " kg/m^3";
  bool any = false, plausible = true;
  double total_kg = 0.0;
  std::string per_link;  // "link 'a' 0.1 kg, link 'b' 0.2 kg" (the first few)
  int listed = 0;
  for (const auto& link : robot.links) {
    if (!link.inertial) continue;
    any = true;
    if (listed++ < 4) {
      per_link += (per_link.empty() ? "" : ", ") + ("link '" + link.name + "' ") + number(link.inertial->mass_kg) + " kg";
    } else if (listed == 5) {
      per_link += ", ...";
    }
    const double m = link.inertial->mass_kg;
    if (!(m > 0.0) || !std::isfinite(m)) {
      warnings.push_back(item_where + ": link '" + link.name + "': <mass value> " + number(m) +
                         " is not positive and finite" + fallback);
      plausible = false;
    }
    total_kg += m;
  }
  if (!any || !plausible) return std::nullopt;
  const double density = total_kg / volume_m3;
  if (!(density >= options.min_plausible_density_kg_m3 && density <= options.max_plausible_density_kg_m3)) {
    warnings.push_back(item_where + ": URDF mass " + number(total_kg) + " kg (" + per_link + ") over the volume " +
                       number(volume_m3) +
                       " m^3 is a density of " + number(density) + " kg/m^3, outside [" +
                       number(options.min_plausible_density_kg_m3) + ", " +
                       number(options.max_plausible_density_kg_m3) + "]" + fallback);
    return std::nullopt;
  }
  return total_kg;
}

namespace {

/// The mesh files of a robot's geometry, each (file, scale) loaded once.
class RobotMeshes {
 public:
  RobotMeshes(const UrdfRobot& robot, const ImportOptions& options) : robot_(robot), options_(options) {}

  /// The objects of geometry `g` of `link` (`role` names it in errors, e.g. "<collision>").
  const std::vector<detail::MeshObject>& of(const UrdfLink& link, const UrdfGeometry& g, const std::string& role) {
    const std::string where = "link '" + link.name + "' " + role;
    if (g.mesh_file.empty()) {
      std::string tried;
      for (const auto& c : g.mesh_candidates) tried += (tried.empty() ? "" : ", ") + c.string();
      failIn(robot_.file, where, "mesh '" + g.mesh_filename + "' not found (looked for " + tried + ")");
    }
    const auto key = std::make_pair(g.mesh_file.string(),
                                    std::vector<double>{g.mesh_scale.x(), g.mesh_scale.y(), g.mesh_scale.z()});
    auto found = loaded_.find(key);
    if (found != loaded_.end()) return found->second;
    try {
      return loaded_.emplace(key, detail::loadMeshObjects(g.mesh_file, g.mesh_scale, options_)).first->second;
    } catch (const CatalogError& error) {
      failIn(robot_.file, where, error.what());
    }
  }

 private:
  const UrdfRobot& robot_;
  const ImportOptions& options_;
  std::map<std::pair<std::string, std::vector<double>>, std::vector<detail::MeshObject>> loaded_;
};

/// Appends link `l`'s collision geometry to item.parts (recording the link of each part in
/// `part_link`) and its visual geometry to item.visual_mesh; where only one of <visual> and
/// <collision> is given, it serves both. Keeps the first visual colour in `color`.
void addLinkGeometry(const UrdfRobot& robot, std::size_t l, const Eigen::Isometry3d& link_pose, RobotMeshes& meshes,
                     const ImportOptions& options, ItemModel& item, std::vector<std::size_t>& part_link,
                     std::optional<Eigen::Vector3f>& color) {
  const UrdfLink& link = robot.links[l];
  const bool has_collision = !link.collisions.empty();
  const auto& collisions = has_collision ? link.collisions : link.visuals;
  const auto& visuals = link.visuals.empty() ? link.collisions : link.visuals;
  const std::string collision_role = has_collision ? "<collision>" : "<visual> (as collision)";
  for (const auto& g : collisions) {
    const Eigen::Isometry3d pose = link_pose * g.origin;
    std::vector<ItemPart> parts;
    switch (g.kind) {
      case UrdfGeometry::Kind::Mesh: {
        const auto& objects = meshes.of(link, g, collision_role);
        try {
          detail::requireManifoldIfSingle(g.mesh_file, objects, options);
          parts = detail::convexPartsOf(g.mesh_file, objects, pose);
        } catch (const CatalogError& error) {
          failIn(robot.file, "link '" + link.name + "' " + collision_role, error.what());
        }
        break;
      }
      case UrdfGeometry::Kind::Box: parts.push_back(makeBoxPart(g.box_size_m, pose)); break;
      case UrdfGeometry::Kind::Cylinder: parts.push_back(makeCylinderPart(g.radius_m, g.length_m, pose)); break;
      case UrdfGeometry::Kind::Sphere: parts.push_back(makeSpherePart(g.radius_m, pose)); break;
    }
    for (auto& part : parts) {
      item.parts.push_back(std::move(part));
      part_link.push_back(l);
    }
  }
  for (const auto& g : visuals) {
    const Eigen::Isometry3d pose = link_pose * g.origin;
    if (!color && g.color_rgb) color = g.color_rgb;
    switch (g.kind) {
      case UrdfGeometry::Kind::Mesh:
        for (const auto& object : meshes.of(link, g, link.visuals.empty() ? "<collision> (as visual)" : "<visual>")) {
          item.visual_mesh.append(object.mesh, pose);
        }
        break;
      case UrdfGeometry::Kind::Box: item.visual_mesh.append(makeBoxPart(g.box_size_m, pose).hull.surface()); break;
      case UrdfGeometry::Kind::Cylinder:
        item.visual_mesh.append(makeCylinderPart(g.radius_m, g.length_m, pose).hull.surface());
        break;
      case UrdfGeometry::Kind::Sphere: item.visual_mesh.append(makeSpherePart(g.radius_m, pose).hull.surface()); break;
    }
  }
}

/// Link `l`'s mass properties in the item frame from its <inertial> (`frame`: the inertial
/// frame in the item frame): its own inertia when plausible, else that of its geometry
/// (`part_props` of its parts) with its mass, or a point mass when it has no geometry.
MassProperties linkMass(const UrdfLink& link, std::size_t l, const Eigen::Isometry3d& frame, const ItemModel& item,
                        const std::vector<MassProperties>& part_props, const std::vector<std::size_t>& part_link,
                        const std::string& item_where, std::vector<std::string>& warnings) {
  const double m = link.inertial->mass_kg;
  std::vector<MassProperties> own_parts;
  std::vector<Eigen::Vector3d> own_points;
  for (std::size_t p = 0; p < item.parts.size(); ++p) {
    if (part_link[p] != l) continue;
    own_parts.push_back(part_props[p]);
    own_points.insert(own_points.end(), item.parts[p].hull.vertices.begin(), item.parts[p].hull.vertices.end());
  }
  std::string problem = "not given";
  Eigen::Matrix3d inertia_in_item = Eigen::Matrix3d::Zero();
  if (link.inertial->inertia) {
    inertia_in_item = frame.linear() * *link.inertial->inertia * frame.linear().transpose();
    problem = inertiaProblem(m, inertia_in_item, frame.translation(), own_points);
  }
  if (problem.empty()) {
    MassProperties props;
    props.mass_kg = m;
    for (const auto& p : own_parts) props.volume_m3 += p.volume_m3;
    props.center_of_mass = frame.translation();
    props.inertia_about_com = inertia_in_item;
    return props;
  }
  if (link.inertial->inertia) {
    warnings.push_back(item_where + ": link '" + link.name + "': <inertia> " + describe(*link.inertial->inertia) + " is " +
                       problem + (own_parts.empty() ? ": a point mass" : ": inertia from the link's geometry"));
  }
  if (own_parts.empty()) {
    MassProperties point;
    point.mass_kg = m;
    point.center_of_mass = frame.translation();
    return point;
  }
  return withMass(combined(own_parts), m);  // centre of mass of the geometry too
}

/// The item's mass properties: from the URDF's <inertial> elements when asked for and
/// plausible (item.mass_source "urdf"), else from the geometry at the default density
/// ("density", or "density (fallback)" with a warning saying why).
MassProperties itemMass(const UrdfRobot& robot, const std::vector<Eigen::Isometry3d>& link_poses, ItemModel& item,
                        const std::vector<std::size_t>& part_link, const ImportOptions& options) {
  std::vector<MassProperties> part_props;
  double volume_m3 = 0.0;
  for (const auto& part : item.parts) {
    part_props.push_back(massPropertiesOfPart(part, options.density_kg_m3));
    volume_m3 += part_props.back().volume_m3;
  }
  const MassProperties geometry = combined(part_props);
  const std::string item_where = "item '" + item.name + "'";
  item.mass_source = "density";
  bool any_inertial = false;
  for (const auto& link : robot.links) any_inertial = any_inertial || link.inertial.has_value();
  if (options.mass_from != MassFrom::Urdf || !any_inertial) return geometry;
  for (std::size_t l = 0; l < robot.links.size(); ++l) {
    if (!robot.links[l].inertial && std::find(part_link.begin(), part_link.end(), l) != part_link.end()) {
      item.warnings.push_back(item_where + ": link '" + robot.links[l].name +
                              "' has geometry but no <inertial>: counted as massless");
    }
  }
  if (!plausibleUrdfMass(robot, volume_m3, options, item.name, item.warnings)) {
    item.mass_source = "density (fallback)";
    return geometry;
  }
  std::vector<MassProperties> link_props;
  for (std::size_t l = 0; l < robot.links.size(); ++l) {
    const UrdfLink& link = robot.links[l];
    if (!link.inertial) continue;
    link_props.push_back(linkMass(link, l, link_poses[l] * link.inertial->origin, item, part_props, part_link,
                                  item_where, item.warnings));
  }
  MassProperties mass = link_props.size() == 1 ? link_props.front() : combined(link_props);
  mass.volume_m3 = volume_m3;
  const Eigen::Vector3d moments = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(mass.inertia_about_com).eigenvalues();
  if (!(moments.minCoeff() > 0.0)) {
    item.warnings.push_back(item_where + ": the composed inertia " + describe(mass.inertia_about_com) +
                            " is not positive definite: mass " + number(mass.mass_kg) +
                            " kg spread over the geometry instead");
    mass = withMass(geometry, mass.mass_kg);
  }
  item.mass_source = "urdf";
  return mass;
}

/// The first link's <lateral_friction> (a warning for each link that gives another).
void applyFriction(const UrdfRobot& robot, ItemModel& item) {
  for (const auto& link : robot.links) {
    if (!link.lateral_friction) continue;
    if (item.friction < 0.0) {
      item.friction = *link.lateral_friction;
    } else if (*link.lateral_friction != item.friction) {
      item.warnings.push_back("item '" + item.name + "': link '" + link.name + "': <lateral_friction> " +
                              number(*link.lateral_friction) + " differs from the first link's " +
                              number(item.friction) + ": the first is used");
    }
  }
}

ItemModel buildItem(const UrdfRobot& robot, const std::string& name, const ImportOptions& options) {
  if (!(options.density_kg_m3 > 0.0) || !std::isfinite(options.density_kg_m3)) {
    failIn(robot.file, "", "ImportOptions.density_kg_m3 must be positive, got " + number(options.density_kg_m3));
  }
  const std::vector<Eigen::Isometry3d> link_poses = fixedLinkPoses(robot);
  RobotMeshes meshes(robot, options);
  ItemModel item;
  item.name = name;
  item.category = "imported";
  item.source = robot.file.string();
  std::vector<std::size_t> part_link;  // the link of each part
  std::optional<Eigen::Vector3f> color;
  for (std::size_t l = 0; l < robot.links.size(); ++l) {
    addLinkGeometry(robot, l, link_poses[l], meshes, options, item, part_link, color);
  }
  if (item.parts.empty()) failIn(robot.file, "", "no link has <collision> or <visual> geometry");

  const MassProperties mass = itemMass(robot, link_poses, item, part_link, options);
  if (!std::isfinite(mass.mass_kg) || !mass.center_of_mass.allFinite() || !mass.inertia_about_com.allFinite()) {
    double volume_m3 = 0.0;
    for (const auto& part : item.parts) volume_m3 += massPropertiesOfPart(part, options.density_kg_m3).volume_m3;
    failIn(robot.file, "", "mass properties are not finite (mass " + number(mass.mass_kg) + " kg, volume " +
                               number(volume_m3) + " m^3): geometry too large or too far from the origin");
  }
  recenterOnCenterOfMass(item, mass);
  applyFriction(robot, item);
  item.color_rgb = color ? *color : detail::colorFromName(robot.file.stem().string());
  return item;
}

}  // namespace

ItemModel buildUrdfItem(const UrdfRobot& robot, const std::string& name, const ImportOptions& options) {
  try {
    return buildItem(robot, name, options);
  } catch (const GeometryError& error) {
    failIn(robot.file, "", std::string("degenerate geometry: ") + error.what());
  }
}

void resolveMeshFilename(const fs::path& model_file, UrdfGeometry& geometry) { resolveMesh(model_file, geometry); }

ItemModel importUrdfItem(const fs::path& urdf_file, const ImportOptions& options) {
  return buildUrdfItem(readUrdf(urdf_file), urdf_file.stem().string(), options);
}

}  // namespace deepbin
