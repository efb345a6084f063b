// Contact manifolds between two convex polyhedra: the multi-point contact a physics
// engine needs for stacked convex parts to come to rest (libccd gives one point only).
#pragma once

#include "geometry/mesh.hpp"

namespace deepbin {

/// One contact point, in ODE's convention: moving polyhedron A by `depth_m` along
/// `normal` (unit, pointing from B towards A) separates the two at this point.
struct ContactPoint {
  Eigen::Vector3d position;  // world frame [m], on or between the two surfaces
  Eigen::Vector3d normal;    // world frame, unit, from B to A
  double depth_m = 0.0;      // penetration depth >= 0
};

/// Writes up to `max_contacts` (>= 1) contact points between polyhedron `a` placed at
/// `pose_a` and `b` at `pose_b` to `out`, all with the same normal; returns how many
/// (0 when they do not touch). Face-face and edge-face contacts give a manifold of 2-8
/// points spanning the touching area; edge-edge and vertex contacts give one.
/// Both polyhedra are given in their own frames (faces outward, CCW).
/// Throws GeometryError if a polyhedron is not closed (every edge in exactly two faces),
/// has bad indices or non-finite values, if a pose is not finite or max_contacts < 1.
/// Convenience form: prepared shapes are kept in a per-thread cache (1024 slots keyed by
/// a hash of the polyhedron's contents), so repeated pairs cost one hash per body; for
/// speed, prepare once and use the overload below.
int convexContacts(const ConvexPolyhedron& a, const Eigen::Isometry3d& pose_a,
                   const ConvexPolyhedron& b, const Eigen::Isometry3d& pose_b,
                   int max_contacts, ContactPoint* out);

/// A convex polyhedron prepared once for repeated contact queries: vertices as x/y/z
/// arrays, faces (adjacent coplanar faces, normals within ~1.4e-5 rad, merged into one
/// polygon, so triangulated hulls clip whole), and every edge with its two faces.
/// Own frame, metres.
struct ConvexContactShape {
  struct Edge {
    int vertex0 = 0, vertex1 = 0;  // endpoints; face0 holds the half-edge vertex0 -> vertex1
    int face0 = 0, face1 = 0;      // the two faces meeting at the edge
    Eigen::Vector3d normals_cross; // face_normals[face1] x face_normals[face0] (Gauss arc)
    double half_length_m = 0.0;    // half the edge's length [m]
  };
  std::vector<double> x, y, z;               // (V) vertex coordinates [m]
  std::vector<Eigen::Vector3d> face_normals; // (F) outward, unit
  std::vector<double> face_offsets;          // (F) [m], normal.dot(p) <= offset inside
  std::vector<int> face_begin;               // (F+1) ranges into face_vertices
  std::vector<int> face_vertices;            // counter-clockwise from outside
  std::vector<int> vertex_face_begin;        // (V+1) ranges into vertex_faces
  std::vector<int> vertex_faces;             // faces around each vertex
  std::vector<Edge> edges;                   // (E)
  std::vector<int> edge_ends;                // (2E) edges[e]'s vertex0, vertex1 (compact copy)
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // mean of the vertices [m]
  Eigen::AlignedBox3d bounds;                          // [m]

  ConvexContactShape() = default;
  /// Throws GeometryError naming `what` if the polyhedron cannot be used (see above).
  explicit ConvexContactShape(const ConvexPolyhedron& polyhedron,
                              const char* what = "convex polyhedron") {
    assign(polyhedron, what);
  }
  /// Rebuilds from `polyhedron`, reusing this object's storage.
  void assign(const ConvexPolyhedron& polyhedron, const char* what = "convex polyhedron");
  int vertexCount() const { return static_cast<int>(x.size()); }
  int faceCount() const { return static_cast<int>(face_normals.size()); }
  Eigen::Vector3d vertex(int i) const { return {x[i], y[i], z[i]}; }
};

/// Same contract as above on prepared shapes; the fast path the simulator should use.
/// Cost: a face of either body beyond the other's bounding box rejects at once; else SAT
/// over face normals (pruned) and Gauss-map-tested edge pairs near the
/// overlap, then reference/incident face clipping. No heap allocation once warmed up.
int convexContacts(const ConvexContactShape& a, const Eigen::Isometry3d& pose_a,
                   const ConvexContactShape& b, const Eigen::Isometry3d& pose_b,
                   int max_contacts, ContactPoint* out);

}  // namespace deepbin
