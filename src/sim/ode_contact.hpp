// ODE geometry for the pile: per-geom data (which item, which polyhedron), the
// multi-point polyhedral collider installed with dSetColliderOverride for the pairs
// where ODE's own (libccd) collider returns a single contact, and pose conversions.
#pragma once

#include "geometry/convex_contact.hpp"

#ifndef dDOUBLE
#define dDOUBLE
#endif
#include <ode/ode.h>

namespace deepbin::ode_contact {

/// Attached to every geom with dGeomSetData. `shape` is the geom's shape in the geom's
/// own frame (exact for boxes, faceted for cylinders and capsules), prepared once.
struct GeomInfo {
  int pile_slot = -1;                          // index of the item in the pile; -1: crate
  const ConvexContactShape* shape = nullptr;
};

/// Installs the polyhedral collider for convex-convex, convex-box, convex-cylinder,
/// convex-capsule, cylinder-cylinder and capsule-cylinder pairs (once per process).
void installPolyhedralColliders();

/// True only when dCollide(o1, o2) certainly returns no contact, decided more cheaply than
/// the collider would: for a cylinder and a box (ODE's own collider, which starts with a
/// costly set-up), a separating axis among the first seven that collider tests (the box's
/// faces, the cylinder's axis, their cross products), by a margin far above the rounding
/// differences to ODE's arithmetic. False for every other pair.
bool certainlyApart(dGeomID o1, dGeomID o2);

/// A box polyhedron of the given full edge lengths, centred at the origin.
ConvexPolyhedron boxPolyhedron(const Eigen::Vector3d& size_m);

Eigen::Isometry3d geomPose(dGeomID geom);
void toOdeRotation(const Eigen::Matrix3d& rotation, dMatrix3 out);

}  // namespace deepbin::ode_contact
