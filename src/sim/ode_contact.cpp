// The polyhedral multi-point collider wired into ODE, and ODE pose conversions.
#include "sim/ode_contact.hpp"

#include "geometry/convex_contact.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <mutex>

namespace deepbin::ode_contact {
namespace {

constexpr int kMaxContacts = 16;

int polyhedralCollider(dGeomID o1, dGeomID o2, int flags, dContactGeom* contact, int skip) {
  const auto* info1 = static_cast<const GeomInfo*>(dGeomGetData(o1));
  const auto* info2 = static_cast<const GeomInfo*>(dGeomGetData(o2));
  if (info1 == nullptr || info2 == nullptr || info1->shape == nullptr || info2->shape == nullptr) return 0;
  const int max_contacts = std::clamp(flags & 0xffff, 1, kMaxContacts);
  std::array<ContactPoint, kMaxContacts> points;
  int n = 0;
  try {
    n = convexContacts(*info1->shape, geomPose(o1), *info2->shape, geomPose(o2), max_contacts, points.data());
  } catch (const std::exception&) {
    // No exception may cross ODE's C code; a non-finite pose is caught as an explosion.
    return 0;
  }
  for (int i = 0; i < n; ++i) {
    auto* c = reinterpret_cast<dContactGeom*>(reinterpret_cast<char*>(contact) + i * skip);
    for (int k = 0; k < 3; ++k) {
      c->pos[k] = points[i].position[k];
      c->normal[k] = points[i].normal[k];
    }
    c->pos[3] = c->normal[3] = 0;
    c->depth = points[i].depth_m;
    c->g1 = o1;
    c->g2 = o2;
    c->side1 = c->side2 = -1;
  }
  return n;
}

// An axis must separate by this much [m] to certify separation: ODE's collider computes the
// same projections with a differently normalised axis, and the largest rounding difference
// (in r sqrt(1 - c^2) at c near 1, about r * 6e-8) stays below 1e-7 m for parts under 1 m.
constexpr double kApartMargin_m = 1e-6;
// Axes ODE tests only when their squared length exceeds 1e-6; ours must exceed it surely.
constexpr double kTestedAxisLength2 = 2e-6;

// A cylinder and a box as ODE's cylinder-box collider sees them (world frame).
struct CylinderBoxPair {
  const dReal* cylinder_position;
  dVector3 cylinder_axis;  // the cylinder rotation's third column
  dReal radius, length;
  const dReal* box_position;
  const dReal* box_rotation;  // 3x4, row-major
  dVector3 box_half;
};

// ODE's separating-axis test (sCylinderBoxData::_cldTestAxis) on `axis`, with the margin.
bool separatesBy(const CylinderBoxPair& p, const double axis[3], double length) {
  const double n[3] = {axis[0] / length, axis[1] / length, axis[2] / length};
  const double c =
      std::clamp(p.cylinder_axis[0] * n[0] + p.cylinder_axis[1] * n[1] + p.cylinder_axis[2] * n[2], -1.0, 1.0);
  const double cylinder_reach = std::abs(c) * (0.5 * p.length) + p.radius * std::sqrt(std::max(0.0, 1.0 - c * c));
  double box_reach = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double* r = p.box_rotation;
    box_reach += std::abs(r[k] * n[0] + r[4 + k] * n[1] + r[8 + k] * n[2]) * p.box_half[k];
  }
  double distance = 0.0;
  for (int k = 0; k < 3; ++k) distance += (p.cylinder_position[k] - p.box_position[k]) * n[k];
  return std::abs(distance) > cylinder_reach + box_reach + kApartMargin_m;
}

bool cylinderBoxApart(dGeomID cylinder, dGeomID box) {
  CylinderBoxPair p;
  p.cylinder_position = dGeomGetPosition(cylinder);
  const dReal* cylinder_rotation = dGeomGetRotation(cylinder);
  for (int k = 0; k < 3; ++k) p.cylinder_axis[k] = cylinder_rotation[4 * k + 2];
  dGeomCylinderGetParams(cylinder, &p.radius, &p.length);
  p.box_position = dGeomGetPosition(box);
  p.box_rotation = dGeomGetRotation(box);
  dGeomBoxGetLengths(box, p.box_half);
  for (int k = 0; k < 3; ++k) p.box_half[k] *= 0.5;
  const double* r = p.box_rotation;
  const double* a = p.cylinder_axis;
  // In ODE's order: the box's face normals, the cylinder's axis, axis x each box edge.
  for (int k = 0; k < 3; ++k) {
    const double face[3] = {r[k], r[4 + k], r[8 + k]};
    if (separatesBy(p, face, std::sqrt(face[0] * face[0] + face[1] * face[1] + face[2] * face[2]))) return true;
  }
  if (separatesBy(p, a, std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]))) return true;
  for (int k = 0; k < 3; ++k) {
    const double e[3] = {r[k], r[4 + k], r[8 + k]};
    const double cross[3] = {a[1] * e[2] - a[2] * e[1], a[2] * e[0] - a[0] * e[2], a[0] * e[1] - a[1] * e[0]};
    const double length2 = cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2];
    if (length2 > kTestedAxisLength2 && separatesBy(p, cross, std::sqrt(length2))) return true;
  }
  return false;
}

}  // namespace

bool certainlyApart(dGeomID o1, dGeomID o2) {
  const int c1 = dGeomGetClass(o1), c2 = dGeomGetClass(o2);
  // A static box (the crate's, axis-aligned) already passed the equivalent of the box-face
  // tests in the space's bounding-box check: not worth testing.
  if (c1 == dCylinderClass && c2 == dBoxClass) return dGeomGetBody(o2) != nullptr && cylinderBoxApart(o1, o2);
  if (c1 == dBoxClass && c2 == dCylinderClass) return dGeomGetBody(o1) != nullptr && cylinderBoxApart(o2, o1);
  return false;
}

void installPolyhedralColliders() {
  static std::once_flag once;
  std::call_once(once, [] {
    dSetColliderOverride(dConvexClass, dConvexClass, &polyhedralCollider);
    dSetColliderOverride(dConvexClass, dBoxClass, &polyhedralCollider);
    dSetColliderOverride(dConvexClass, dCylinderClass, &polyhedralCollider);
    dSetColliderOverride(dConvexClass, dCapsuleClass, &polyhedralCollider);
    dSetColliderOverride(dCylinderClass, dCylinderClass, &polyhedralCollider);
    dSetColliderOverride(dCapsuleClass, dCylinderClass, &polyhedralCollider);
  });
}

ConvexPolyhedron boxPolyhedron(const Eigen::Vector3d& size_m) {
  ConvexPolyhedron box;
  const Eigen::Vector3d h = size_m / 2;
  for (int i = 0; i < 8; ++i) {
    box.vertices.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  }
  // Faces counter-clockwise seen from outside.
  const int faces[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
  const Eigen::Vector3d normals[6] = {-Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitX(),
                                      -Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitY(),
                                      -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ()};
  for (int f = 0; f < 6; ++f) {
    ConvexPolyhedron::Face face;
    face.vertex_indices.assign(faces[f], faces[f] + 4);
    const Eigen::Vector3d& a = box.vertices[face.vertex_indices[0]];
    const Eigen::Vector3d& b = box.vertices[face.vertex_indices[1]];
    const Eigen::Vector3d& c = box.vertices[face.vertex_indices[2]];
    if ((b - a).cross(c - b).dot(normals[f]) < 0) std::reverse(face.vertex_indices.begin(), face.vertex_indices.end());
    face.normal = normals[f];
    face.offset = normals[f].cwiseAbs().dot(h);
    box.faces.push_back(face);
  }
  return box;
}

Eigen::Isometry3d geomPose(dGeomID geom) {
  const dReal* p = dGeomGetPosition(geom);
  const dReal* r = dGeomGetRotation(geom);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) pose.linear()(i, j) = r[i * 4 + j];
    pose.translation()[i] = p[i];
  }
  return pose;
}

void toOdeRotation(const Eigen::Matrix3d& rotation, dMatrix3 out) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out[i * 4 + j] = rotation(i, j);
    out[i * 4 + 3] = 0;
  }
}

}  // namespace deepbin::ode_contact
