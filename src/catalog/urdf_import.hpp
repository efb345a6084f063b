// Reading a URDF (tinyxml2) as what it says: its links, their <inertial>, <visual> and
// <collision> elements, its joints; and building the one rigid item it describes.
#pragma once

#include "catalog/catalog.hpp"

#include <optional>

namespace deepbin {

/// One <geometry> of a <visual> or <collision>, in its link's frame.
struct UrdfGeometry {
  enum class Kind { Mesh, Box, Cylinder, Sphere };
  Kind kind = Kind::Mesh;
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // <origin xyz rpy> in the link
  std::string mesh_filename;             // as written (Mesh)
  std::filesystem::path mesh_file;       // resolved; empty when no candidate exists
  std::vector<std::filesystem::path> mesh_candidates;  // the paths tried, for the error
  Eigen::Vector3d mesh_scale = Eigen::Vector3d::Ones();
  Eigen::Vector3d box_size_m = Eigen::Vector3d::Zero();  // full edge lengths
  double radius_m = 0.0;                                 // Cylinder, Sphere
  double length_m = 0.0;                                 // Cylinder (along z)
  std::optional<Eigen::Vector3f> color_rgb;              // <visual><material> colour
};

struct UrdfInertial {
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // centre of mass and inertia axes
  double mass_kg = 0.0;          // as written: may be <= 0 or not finite (checked when used)
  std::optional<Eigen::Matrix3d> inertia;  // about origin, in origin's axes; absent: not given
};

struct UrdfLink {
  std::string name;
  std::optional<UrdfInertial> inertial;
  std::vector<UrdfGeometry> visuals;
  std::vector<UrdfGeometry> collisions;
  std::optional<double> lateral_friction;  // <contact><lateral_friction> (pybullet)
};

struct UrdfJoint {
  std::string name;
  std::string type;  // "fixed", "revolute", ...
  std::string parent, child;
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // child frame in parent frame
};

struct UrdfRobot {
  std::filesystem::path file;
  std::string name;
  std::vector<UrdfLink> links;  // file order
  std::vector<UrdfJoint> joints;
};

/// Parses `file`. Throws CatalogError naming the file (and link, element and value) for
/// malformed XML, a root that is not <robot>, several <robot>s, a number that is not a
/// number, a negative size or scale, a geometry of an unknown kind.
UrdfRobot readUrdf(const std::filesystem::path& file);

/// Each link's pose in the frame of the root link, composed through the joints. Throws
/// CatalogError when the robot is not one rigid item: a joint that is not fixed, a joint
/// naming an unknown link, a link with two parents, links not joined to one tree.
std::vector<Eigen::Isometry3d> fixedLinkPoses(const UrdfRobot& robot);

/// Reads a Gazebo SDF model (sdf_import.cpp) into the same robot model: one <model>, its
/// links with their <pose> in the model frame folded into each geometry's and inertial's
/// origin, fixed joints only. Throws CatalogError naming the file, link and value (also for
/// what is not imported: several or nested models, <include>, poses relative_to a frame).
UrdfRobot readSdf(const std::filesystem::path& file);

/// Sets geometry.mesh_file (and mesh_candidates) from geometry.mesh_filename, resolved as a
/// URDF beside `model_file` would (relative, package://, model://, file://, absolute).
void resolveMeshFilename(const std::filesystem::path& model_file, UrdfGeometry& geometry);

/// The mesh files the robot references that exist (resolved paths, each once).
std::vector<std::filesystem::path> referencedMeshFiles(const UrdfRobot& robot);

/// The sum of the robot's <inertial> masses when options.mass_from is Urdf, some link gives
/// one, every one is positive and finite and the density over `volume_m3` lies within the
/// options' plausible bounds; else nullopt, with a warning naming `item_name`, the link and
/// the value when a mass was given but refused.
std::optional<double> plausibleUrdfMass(const UrdfRobot& robot, double volume_m3, const ImportOptions& options,
                                        const std::string& item_name, std::vector<std::string>& warnings);

/// The rigid item `robot` describes (see importUrdfItem in catalog.hpp), named `name`.
ItemModel buildUrdfItem(const UrdfRobot& robot, const std::string& name, const ImportOptions& options);

}  // namespace deepbin
