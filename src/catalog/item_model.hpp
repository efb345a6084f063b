// The constant model of one graspable item: its collision parts, its visual mesh, its
// mass properties and surface properties. Poses of items in a pile live elsewhere (sim).
#pragma once

#include "geometry/mass_properties.hpp"
#include "geometry/mesh.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace deepbin {

/// One convex collision part of an item, in the item frame (origin at the item's centre
/// of mass). Primitives are kept as primitives so the physics engine can use its exact
/// multi-contact colliders; every part also carries its convex polyhedron (for planning,
/// rendering and the convex collider).
struct ItemPart {
  enum class Shape { Box, Sphere, Cylinder, Capsule, Convex };
  Shape shape = Shape::Convex;
  Eigen::Isometry3d pose_in_item = Eigen::Isometry3d::Identity();
  Eigen::Vector3d box_size_m = Eigen::Vector3d::Zero();  // Box: full edge lengths
  double radius_m = 0.0;                                 // Sphere, Cylinder, Capsule
  double length_m = 0.0;  // Cylinder: full height; Capsule: length of the cylinder part
  /// The part's hull in the item frame (for primitives, a faceted approximation with its
  /// vertices on the primitive's surface). For Shape::Convex the hull IS the geometry and
  /// pose_in_item stays the identity (never apply pose_in_item to a Convex hull).
  ConvexPolyhedron hull;
};

struct ItemModel {
  std::string name;       // unique in its catalog, e.g. "mug_03" or "random_objects/042"
  std::string category;   // "box", "can", "bottle", "mug", "hammer", ... or "imported"
  std::string source;     // "builtin" or the mesh or URDF file it was imported from
  std::vector<ItemPart> parts;  // what physics (ODE) and collision checking (FCL) use
  /// Item frame, what the renderer draws: a URDF's <visual> geometry (its <collision>
  /// geometry when it gives no visual), else the imported mesh or the parts' surfaces.
  TriangleMesh visual_mesh;
  MassProperties mass;        // centre_of_mass == 0 in the item frame (by construction)
  /// Where the mass came from: "density" (volume x density), "urdf" (the URDF's
  /// <inertial> elements), or "density (fallback)" when the URDF's mass was implausible.
  std::string mass_source = "density";
  /// Problems the import worked around (an implausible URDF mass or inertia, ...), each
  /// naming the item, the link and the value. Not part of the catalog hash.
  std::vector<std::string> warnings;
  double friction = -1.0;     // nominal Coulomb friction; < 0: draw at random per episode
  Eigen::Vector3f color_rgb{0.6f, 0.6f, 0.6f};

  /// Axis-aligned extents of all parts in the item frame [m].
  Eigen::AlignedBox3d bounds() const;
};

/// Moves every part and the visual mesh so that the item frame's origin is the centre of
/// mass `props.center_of_mass`, and stores `props` (with a zero centre) in the item.
void recenterOnCenterOfMass(ItemModel& item, const MassProperties& props);

}  // namespace deepbin
