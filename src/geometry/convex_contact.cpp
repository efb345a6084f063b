// Multi-point contact manifolds between two convex polyhedra: exact separating-axis test
// (face normals, Gauss-map-pruned edge pairs), then reference/incident face clipping.
#include "geometry/convex_contact.hpp"

#include <ccd/ccd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

namespace deepbin {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// A face of B is chosen as reference only if it separates better than A's best face by
// this much, and an edge pair only if better than the chosen face by kEdgeBias_m: keeps
// the manifold stable when axes tie (face-face contacts), at most this much deeper.
constexpr double kFaceBias_m = 1e-7;
constexpr double kEdgeBias_m = 1e-6;
// Slack when culling edges against the overlap region [m].
constexpr double kCullSlack_m = 1e-7;

std::string describe(const char* what) { return what ? std::string(what) : std::string("polyhedron"); }

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

// matrix * vector, written out so that it is inlined.
inline __attribute__((always_inline)) Eigen::Vector3d rotate(const Eigen::Matrix3d& m, const Eigen::Vector3d& v) {
  return m.col(0) * v.x() + m.col(1) * v.y() + m.col(2) * v.z();
}

// Vertex coordinates of one body expressed in the working frame (A's), for support
// queries and for libccd's intersection test.
struct PointSet {
  const double* x = nullptr;
  const double* y = nullptr;
  const double* z = nullptr;
  int count = 0;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();

  Eigen::Vector3d point(int i) const { return {x[i], y[i], z[i]}; }
};

// min over the set of direction . p, stopping early once below `cutoff`.
// `hint` is a vertex tried first (likely low), for a quick exit.
double minProjection(const PointSet& set, const Eigen::Vector3d& direction, double cutoff, int hint) {
  const double dx = direction.x(), dy = direction.y(), dz = direction.z();
  double lowest = dx * set.x[hint] + dy * set.y[hint] + dz * set.z[hint];
  if (lowest < cutoff) return lowest;
  int i = 0;
  for (; i + 4 <= set.count; i += 4) {
    const double p0 = dx * set.x[i] + dy * set.y[i] + dz * set.z[i];
    const double p1 = dx * set.x[i + 1] + dy * set.y[i + 1] + dz * set.z[i + 1];
    const double p2 = dx * set.x[i + 2] + dy * set.y[i + 2] + dz * set.z[i + 2];
    const double p3 = dx * set.x[i + 3] + dy * set.y[i + 3] + dz * set.z[i + 3];
    lowest = std::min(lowest, std::min(std::min(p0, p1), std::min(p2, p3)));
    if (lowest < cutoff) return lowest;
  }
  for (; i < set.count; ++i) lowest = std::min(lowest, dx * set.x[i] + dy * set.y[i] + dz * set.z[i]);
  return lowest;
}

int argMinProjection(const PointSet& set, const Eigen::Vector3d& direction) {
  int best = 0;
  double lowest = kInfinity;
  for (int i = 0; i < set.count; ++i) {
    const double p = direction.x() * set.x[i] + direction.y() * set.y[i] + direction.z() * set.z[i];
    if (p < lowest) {
      lowest = p;
      best = i;
    }
  }
  return best;
}

void ccdSupport(const void* object, const ccd_vec3_t* direction, ccd_vec3_t* result) {
  const auto& set = *static_cast<const PointSet*>(object);
  const Eigen::Vector3d negated(-direction->v[0], -direction->v[1], -direction->v[2]);
  const int i = argMinProjection(set, negated);
  result->v[0] = set.x[i];
  result->v[1] = set.y[i];
  result->v[2] = set.z[i];
}

void ccdCenter(const void* object, ccd_vec3_t* center) {
  const auto& set = *static_cast<const PointSet*>(object);
  center->v[0] = set.center.x();
  center->v[1] = set.center.y();
  center->v[2] = set.center.z();
}

// An edge kept for the edge-pair search, in the working frame [m].
struct KeptEdge {
  int index;
  Eigen::Vector3d start, direction, midpoint;
  double radius;
  // For A: its face normals n0, n1 and n1 x n0. For B: the negated normals -n0, -n1
  // and n1 x n0, all in the working frame.
  Eigen::Vector3d normal0, normal1, normals_cross;
};

struct CandidatePoint {
  Eigen::Vector3d position;  // on the incident face, working frame [m]
  double depth_m;
  double u, v;  // coordinates in the reference plane [m]
};

// Per-thread working storage; vectors keep their capacity between calls.
struct Scratch {
  std::vector<double> bx, by, bz;              // B's vertices in A's frame
  std::vector<Eigen::Vector3d> b_normals;      // B's face normals in A's frame
  std::vector<double> b_offsets;               // B's face offsets in A's frame
  std::vector<double> upper_bounds;            // per-face bound on the separation
  std::vector<KeptEdge> kept_a_edges, kept_b_edges;
  std::vector<unsigned char> outcodes_a, outcodes_b;  // vertex outcodes for edge culling
  std::vector<int> surviving_edges;
  std::vector<Eigen::Vector3d> polygon, clipped;
  std::vector<CandidatePoint> candidates;
  std::vector<int> chosen;
  ConvexContactShape shape_a;                  // for the unprepared overload
};

Scratch& scratch() {
  thread_local Scratch instance;
  return instance;
}

// Best (largest) separation over `faces` of one body against `other`'s points.
// Faces whose bound cannot beat `threshold` are skipped. Returns +something > 0 as soon
// as a separating face is found.
struct FaceResult {
  double separation = -kInfinity;
  int face = -1;
};

FaceResult bestFace(const std::vector<Eigen::Vector3d>& normals, const double* offsets,
                    const PointSet& other, double threshold, std::vector<double>& bounds) {
  const int count = static_cast<int>(normals.size());
  bounds.resize(count);
  int most_promising = 0;
  for (int i = 0; i < count; ++i) {
    // The vertex mean is a convex combination of the vertices, so min <= mean.
    bounds[i] = normals[i].dot(other.center) - offsets[i];
    if (bounds[i] > bounds[most_promising]) most_promising = i;
  }
  FaceResult result;
  int hint = 0;  // the support vertex for the best face so far
  const auto evaluate = [&](int i) {
    if (bounds[i] <= std::max(threshold, result.separation)) return;
    const double cutoff = std::max(threshold, result.separation) + offsets[i];
    const double separation = minProjection(other, normals[i], cutoff, hint) - offsets[i];
    if (separation > result.separation) {
      result.separation = separation;
      result.face = i;
      hint = argMinProjection(other, normals[i]);
    }
  };
  evaluate(most_promising);
  if (result.separation > 0.0) return result;
  for (int i = 0; i < count && result.separation <= 0.0; ++i) {
    if (i != most_promising) evaluate(i);
  }
  return result;
}

// Closest points between segments p0-p1 and q0-q1: on_p on the first, on_q on the second.
void closestPointsOfSegments(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
                             const Eigen::Vector3d& q1, Eigen::Vector3d& on_p, Eigen::Vector3d& on_q) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  if (a <= 1e-30 && e <= 1e-30) {
    // both degenerate
  } else if (a <= 1e-30) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-30) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denominator = a * e - b * b;
      s = denominator > 1e-30 * a * e ? std::clamp((b * f - c * e) / denominator, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  on_p = p0 + s * d1;
  on_q = q0 + t * d2;
}

// Picks up to `max_count` of the candidates spanning the largest area: the deepest, the
// farthest from it, then greedily the one adding most convex-hull area. Writes indices.
void reduceManifold(const std::vector<CandidatePoint>& points, int max_count, double scale_m,
                    std::vector<int>& chosen) {
  chosen.clear();
  const int count = static_cast<int>(points.size());
  if (count == 0) return;
  int deepest = 0;
  for (int i = 1; i < count; ++i) {
    if (points[i].depth_m > points[deepest].depth_m) deepest = i;
  }
  chosen.push_back(deepest);
  if (max_count < 2) return;
  const double min_distance2 = 1e-14 + 1e-12 * scale_m * scale_m;
  int farthest = -1;
  double farthest_distance2 = min_distance2;
  for (int i = 0; i < count; ++i) {
    const double du = points[i].u - points[deepest].u, dv = points[i].v - points[deepest].v;
    const double distance2 = du * du + dv * dv;
    if (distance2 > farthest_distance2) {
      farthest_distance2 = distance2;
      farthest = i;
    }
  }
  if (farthest < 0) return;
  chosen.push_back(farthest);
  const double min_area = 1e-14 + 1e-9 * farthest_distance2;
  while (static_cast<int>(chosen.size()) < max_count) {
    // Order the chosen points counter-clockwise around their mean.
    double mean_u = 0.0, mean_v = 0.0;
    for (int index : chosen) {
      mean_u += points[index].u;
      mean_v += points[index].v;
    }
    mean_u /= static_cast<double>(chosen.size());
    mean_v /= static_cast<double>(chosen.size());
    std::sort(chosen.begin(), chosen.end(), [&](int l, int r) {
      return std::atan2(points[l].v - mean_v, points[l].u - mean_u) <
             std::atan2(points[r].v - mean_v, points[r].u - mean_u);
    });
    int best = -1;
    double best_gain = min_area;
    const int polygon_size = static_cast<int>(chosen.size());
    for (int i = 0; i < count; ++i) {
      double gain = 0.0;
      for (int k = 0; k < polygon_size; ++k) {
        const CandidatePoint& from = points[chosen[k]];
        const CandidatePoint& to = points[chosen[(k + 1) % polygon_size]];
        const double cross = (to.u - from.u) * (points[i].v - from.v) -
                             (to.v - from.v) * (points[i].u - from.u);
        if (cross < 0.0) gain -= 0.5 * cross;  // visible edge: area of the added triangle
      }
      if (gain > best_gain) {
        best_gain = gain;
        best = i;
      }
    }
    if (best < 0) break;
    chosen.push_back(best);
  }
}

// Half-edge tables of one shape, rebuilt per assign (kept per thread for their storage):
// half-edges grouped by start vertex (slots of vertex_faces), their end vertex and the
// face on the other side.
struct HalfEdgeTables {
  std::vector<int> start_vertex, end_vertex, twin_face, fill, group;
};

HalfEdgeTables& halfEdgeTables() {
  thread_local HalfEdgeTables tables;
  return tables;
}

// Builds vertex_face_begin/vertex_faces/edges from the face lists; throws unless every
// edge has exactly one opposite half-edge (closed, consistently oriented).
void buildTopology(ConvexContactShape& shape, const char* what) {
  HalfEdgeTables& tables = halfEdgeTables();
  const int vertex_count = shape.vertexCount(), face_count = shape.faceCount();
  const int half_edge_count = static_cast<int>(shape.face_vertices.size());
  shape.vertex_face_begin.assign(vertex_count + 1, 0);
  for (int k = 0; k < half_edge_count; ++k) ++shape.vertex_face_begin[shape.face_vertices[k] + 1];
  for (int i = 0; i < vertex_count; ++i) shape.vertex_face_begin[i + 1] += shape.vertex_face_begin[i];
  shape.vertex_faces.resize(half_edge_count);
  tables.start_vertex.resize(half_edge_count);
  tables.end_vertex.resize(half_edge_count);
  tables.twin_face.resize(half_edge_count);
  tables.fill.assign(shape.vertex_face_begin.begin(), shape.vertex_face_begin.end() - 1);
  for (int f = 0; f < face_count; ++f) {
    const int begin = shape.face_begin[f], end = shape.face_begin[f + 1];
    for (int k = begin; k < end; ++k) {
      const int from = shape.face_vertices[k], to = shape.face_vertices[k + 1 < end ? k + 1 : begin];
      if (from == to) {
        throw GeometryError(describe(what) + ": face " + std::to_string(f) + " repeats vertex " +
                            std::to_string(from) + " consecutively");
      }
      const int slot = tables.fill[from]++;
      tables.start_vertex[slot] = from;
      tables.end_vertex[slot] = to;
      shape.vertex_faces[slot] = f;
    }
  }
  shape.edges.clear();
  shape.edge_ends.clear();
  for (int from = 0; from < vertex_count; ++from) {
    for (int slot = shape.vertex_face_begin[from]; slot < shape.vertex_face_begin[from + 1]; ++slot) {
      const int to = tables.end_vertex[slot];
      int twin_face = -1, twins = 0;
      for (int other = shape.vertex_face_begin[to]; other < shape.vertex_face_begin[to + 1]; ++other) {
        if (tables.end_vertex[other] == from) {
          twin_face = shape.vertex_faces[other];
          ++twins;
        }
      }
      if (twins != 1) {
        throw GeometryError(describe(what) + ": edge " + std::to_string(from) + "-" + std::to_string(to) +
                            " of face " + std::to_string(shape.vertex_faces[slot]) + " has " +
                            std::to_string(twins) +
                            " opposite half-edges, needs exactly 1 (not closed or not consistently oriented)");
      }
      tables.twin_face[slot] = twin_face;
      if (from < to) {
        ConvexContactShape::Edge edge;
        edge.vertex0 = from;
        edge.vertex1 = to;
        edge.face0 = shape.vertex_faces[slot];
        edge.face1 = twin_face;
        edge.normals_cross = shape.face_normals[edge.face1].cross(shape.face_normals[edge.face0]);
        edge.half_length_m = 0.5 * (shape.vertex(to) - shape.vertex(from)).norm();
        shape.edges.push_back(edge);
        shape.edge_ends.push_back(from);
        shape.edge_ends.push_back(to);
      }
    }
  }
}

// Merges groups of adjacent coplanar faces (e.g. triangulated hull facets) into single
// polygons, so that clipping sees the whole flat face. Needs buildTopology first.
// Returns whether anything was merged.
bool mergeCoplanarFaces(ConvexContactShape& shape) {
  constexpr double kCoplanarDot = 1.0 - 1e-10;  // normals within ~1.4e-5 rad
  HalfEdgeTables& tables = halfEdgeTables();
  const int face_count = shape.faceCount(), vertex_count = shape.vertexCount();
  std::vector<int>& group = tables.group;
  group.resize(face_count);
  for (int f = 0; f < face_count; ++f) group[f] = f;
  const auto root = [&](int f) {
    while (group[f] != f) f = group[f] = group[group[f]];
    return f;
  };
  bool merged = false;
  for (const auto& edge : shape.edges) {
    if (shape.face_normals[edge.face0].dot(shape.face_normals[edge.face1]) > kCoplanarDot) {
      const int r0 = root(edge.face0), r1 = root(edge.face1);
      if (r0 != r1) {
        group[std::max(r0, r1)] = std::min(r0, r1);
        merged = true;
      }
    }
  }
  if (!merged) return false;
  for (int f = 0; f < face_count; ++f) group[f] = root(f);

  thread_local std::vector<Eigen::Vector3d> normals;
  thread_local std::vector<double> offsets;
  thread_local std::vector<int> begins, vertices;
  thread_local std::vector<Eigen::Vector3d> normal_sums;
  normal_sums.assign(face_count, Eigen::Vector3d::Zero());
  for (int f = 0; f < face_count; ++f) normal_sums[group[f]] += shape.face_normals[f];
  normals.clear();
  offsets.clear();
  begins.clear();
  vertices.clear();
  for (int f = 0; f < face_count; ++f) {
    if (group[f] != f) continue;
    const int first = static_cast<int>(vertices.size());
    bool chained = false;
    // Find a boundary half-edge of this group, then follow the boundary.
    for (int k = shape.face_begin[f]; k < shape.face_begin[f + 1] && !chained; ++k) {
      const int from = shape.face_vertices[k];
      for (int slot = shape.vertex_face_begin[from]; slot < shape.vertex_face_begin[from + 1]; ++slot) {
        if (shape.vertex_faces[slot] != f || group[tables.twin_face[slot]] == f) continue;
        int current = slot, steps = 0;
        do {
          vertices.push_back(tables.start_vertex[current]);
          const int next_vertex = tables.end_vertex[current];
          int next = -1;
          for (int s = shape.vertex_face_begin[next_vertex]; s < shape.vertex_face_begin[next_vertex + 1]; ++s) {
            if (group[shape.vertex_faces[s]] == f && group[tables.twin_face[s]] != f) {
              next = s;
              break;
            }
          }
          current = next;
        } while (current >= 0 && current != slot && ++steps <= vertex_count);
        chained = current == slot;
        break;
      }
    }
    // An unexpected group (not one convex loop): leave the faces unmerged.
    if (!chained || static_cast<int>(vertices.size()) - first < 3) return false;
    begins.push_back(first);
    const Eigen::Vector3d normal = normal_sums[f].normalized();
    double offset = -kInfinity;
    for (int k = first; k < static_cast<int>(vertices.size()); ++k) offset = std::max(offset, normal.dot(shape.vertex(vertices[k])));
    normals.push_back(normal);
    offsets.push_back(offset);
  }
  begins.push_back(static_cast<int>(vertices.size()));
  shape.face_normals.assign(normals.begin(), normals.end());
  shape.face_offsets.assign(offsets.begin(), offsets.end());
  shape.face_begin.assign(begins.begin(), begins.end());
  shape.face_vertices.assign(vertices.begin(), vertices.end());
  return true;
}

}  // namespace

void ConvexContactShape::assign(const ConvexPolyhedron& polyhedron, const char* what) {
  const int vertex_count = static_cast<int>(polyhedron.vertices.size());
  const int face_count = static_cast<int>(polyhedron.faces.size());
  if (vertex_count < 4 || face_count < 4) {
    throw GeometryError(describe(what) + ": a convex polyhedron needs at least 4 vertices and 4 faces, has " +
                        std::to_string(vertex_count) + " vertices and " + std::to_string(face_count) + " faces");
  }
  x.resize(vertex_count);
  y.resize(vertex_count);
  z.resize(vertex_count);
  centroid.setZero();
  bounds.setEmpty();
  for (int i = 0; i < vertex_count; ++i) {
    const Eigen::Vector3d& p = polyhedron.vertices[i];
    if (!finite(p)) {
      throw GeometryError(describe(what) + ": vertex " + std::to_string(i) + " is not finite");
    }
    x[i] = p.x();
    y[i] = p.y();
    z[i] = p.z();
    centroid += p;
    bounds.extend(p);
  }
  centroid /= static_cast<double>(vertex_count);

  face_normals.resize(face_count);
  face_offsets.resize(face_count);
  face_begin.resize(face_count + 1);
  face_vertices.clear();
  for (int f = 0; f < face_count; ++f) {
    const ConvexPolyhedron::Face& face = polyhedron.faces[f];
    const double length = face.normal.norm();
    if (!finite(face.normal) || !std::isfinite(face.offset) || std::abs(length - 1.0) > 1e-3) {
      throw GeometryError(describe(what) + ": face " + std::to_string(f) +
                          " has a non-unit or non-finite normal (length " + std::to_string(length) + ")");
    }
    if (face.vertex_indices.size() < 3) {
      throw GeometryError(describe(what) + ": face " + std::to_string(f) + " has " +
                          std::to_string(face.vertex_indices.size()) + " vertices, needs at least 3");
    }
    face_normals[f] = face.normal / length;
    face_offsets[f] = face.offset / length;
    face_begin[f] = static_cast<int>(face_vertices.size());
    for (int index : face.vertex_indices) {
      if (index < 0 || index >= vertex_count) {
        throw GeometryError(describe(what) + ": face " + std::to_string(f) + " has vertex index " +
                            std::to_string(index) + " outside [0, " + std::to_string(vertex_count) + ")");
      }
      face_vertices.push_back(index);
    }
  }
  face_begin[face_count] = static_cast<int>(face_vertices.size());

  buildTopology(*this, what);
  if (mergeCoplanarFaces(*this)) buildTopology(*this, what);
}

namespace {

// 64-bit hash over everything assign() reads from a polyhedron: word-wise multiply-xor
// in four independent lanes (speed), folded at the end.
std::uint64_t contentHash(const ConvexPolyhedron& polyhedron) {
  constexpr std::uint64_t kPrime = 1099511628211ull;
  std::uint64_t lanes[4] = {1469598103934665603ull, 0x9e3779b97f4a7c15ull, 0xc2b2ae3d27d4eb4full,
                            0x165667b19e3779f9ull};
  int lane = 0;
  const auto mix = [&](std::uint64_t word) {
    lanes[lane] = (lanes[lane] ^ word) * kPrime;
    lane = (lane + 1) & 3;
  };
  const auto bits = [](double value) {
    std::uint64_t word;
    std::memcpy(&word, &value, sizeof(word));
    return word;
  };
  mix(polyhedron.vertices.size());
  for (const Eigen::Vector3d& v : polyhedron.vertices) {
    mix(bits(v.x()));
    mix(bits(v.y()));
    mix(bits(v.z()));
  }
  mix(polyhedron.faces.size());
  for (const ConvexPolyhedron::Face& face : polyhedron.faces) {
    mix(face.vertex_indices.size() | 0xfeed000000000000ull);
    for (int index : face.vertex_indices) mix(static_cast<std::uint32_t>(index));
    mix(bits(face.normal.x()));
    mix(bits(face.normal.y()));
    mix(bits(face.normal.z()));
    mix(bits(face.offset));
  }
  std::uint64_t hash = 0;
  for (std::uint64_t value : lanes) hash = (hash ^ value ^ (value >> 29)) * kPrime;
  return hash ^ (hash >> 32);
}

// Per-thread cache of prepared shapes, direct-mapped by content hash, so that repeated
// queries on the same polyhedra skip the preparation.
constexpr std::size_t kCacheSlots = 1024;
struct CacheSlot {
  std::uint64_t hash = 0;
  bool valid = false;
  ConvexContactShape shape;
};

const ConvexContactShape& preparedShape(const ConvexPolyhedron& polyhedron, std::uint64_t hash, const char* what) {
  thread_local std::vector<CacheSlot> slots(kCacheSlots);
  CacheSlot& slot = slots[hash % kCacheSlots];
  if (!slot.valid || slot.hash != hash) {
    slot.valid = false;
    slot.shape.assign(polyhedron, what);  // throws on bad input; the slot stays invalid
    slot.hash = hash;
    slot.valid = true;
  }
  return slot.shape;
}

}  // namespace

int convexContacts(const ConvexPolyhedron& a, const Eigen::Isometry3d& pose_a,
                   const ConvexPolyhedron& b, const Eigen::Isometry3d& pose_b,
                   int max_contacts, ContactPoint* out) {
  const std::uint64_t hash_a = contentHash(a), hash_b = contentHash(b);
  const ConvexContactShape* shape_a = &preparedShape(a, hash_a, "convexContacts: polyhedron a");
  if (hash_a % kCacheSlots == hash_b % kCacheSlots && hash_a != hash_b) {
    // b's preparation would overwrite a's slot: keep a copy of a.
    Scratch& work = scratch();
    work.shape_a = *shape_a;
    shape_a = &work.shape_a;
  }
  const ConvexContactShape& shape_b = preparedShape(b, hash_b, "convexContacts: polyhedron b");
  return convexContacts(*shape_a, pose_a, shape_b, pose_b, max_contacts, out);
}

namespace {

// Stage 1: the working frame (A's). B's vertices transformed once into Scratch.
struct WorkingFrame {
  Eigen::Matrix3d rotation;     // B's frame to A's
  Eigen::Vector3d translation;  // B's origin in A's frame [m]
  Eigen::AlignedBox3d b_bounds;
  PointSet a_points, b_points;
};

// B's pose in A's frame: rotation and translation.
void relativePose(const Eigen::Isometry3d& pose_a, const Eigen::Isometry3d& pose_b, Eigen::Matrix3d& rotation,
                  Eigen::Vector3d& translation) {
  rotation = pose_a.linear().transpose() * pose_b.linear();
  translation = pose_a.linear().transpose() * (pose_b.translation() - pose_a.translation());
}

// Stage 0, a cheap exact rejection: a face of one body (normals and offsets in its frame)
// beyond which the other body's bounding box (centre in that frame, axes the columns of
// `axes`, half extents `half`) lies by more than kApartMargin_m. The box holds the other's
// vertices, so that face separates them by more than the margin too: stage 2 would find a
// positive separation among the face axes (it evaluates every face whose bound can beat its
// best so far, and stops only at a positive one) and return no contact. The margin is far
// above the rounding differences between this bound and stage 2's vertex projections, which
// start from the same relative pose.
constexpr double kApartMargin_m = 1e-6;

bool faceSeparatesBox(const std::vector<Eigen::Vector3d>& normals, const std::vector<double>& offsets,
                      const Eigen::Vector3d& centre, const Eigen::Matrix3d& axes, const Eigen::Vector3d& half) {
  const int count = static_cast<int>(normals.size());
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d& n = normals[i];
    const double centre_height = n.dot(centre) - offsets[i] - kApartMargin_m;
    if (!(centre_height > 0.0)) continue;  // the box's reach is >= 0: no need to compute it
    const double reach = std::abs(n.dot(axes.col(0))) * half.x() + std::abs(n.dot(axes.col(1))) * half.y() +
                         std::abs(n.dot(axes.col(2))) * half.z();
    if (centre_height > reach) return true;
  }
  return false;
}

// A face of A beyond B's box, or a face of B beyond A's box (B's pose in A's frame given).
bool faceSeparatesBoxes(const ConvexContactShape& a, const ConvexContactShape& b, const Eigen::Matrix3d& rotation,
                        const Eigen::Vector3d& translation) {
  const Eigen::Vector3d b_centre = rotation * b.bounds.center() + translation;
  if (faceSeparatesBox(a.face_normals, a.face_offsets, b_centre, rotation, 0.5 * b.bounds.sizes())) return true;
  const Eigen::Matrix3d inverse = rotation.transpose();
  const Eigen::Vector3d a_centre = inverse * (a.bounds.center() - translation);
  return faceSeparatesBox(b.face_normals, b.face_offsets, a_centre, inverse, 0.5 * a.bounds.sizes());
}

WorkingFrame expressInFrameOfA(const ConvexContactShape& a, const Eigen::Matrix3d& rotation,
                               const Eigen::Vector3d& translation, const ConvexContactShape& b, Scratch& work) {
  WorkingFrame frame;
  frame.rotation = rotation;
  frame.translation = translation;
  const int b_vertex_count = b.vertexCount();
  work.bx.resize(b_vertex_count);
  work.by.resize(b_vertex_count);
  work.bz.resize(b_vertex_count);
  for (int i = 0; i < b_vertex_count; ++i) {
    const Eigen::Vector3d p = rotate(frame.rotation, b.vertex(i)) + frame.translation;
    work.bx[i] = p.x();
    work.by[i] = p.y();
    work.bz[i] = p.z();
    frame.b_bounds.extend(p);
  }
  frame.a_points = PointSet{a.x.data(), a.y.data(), a.z.data(), a.vertexCount(), a.centroid};
  frame.b_points = PointSet{work.bx.data(), work.by.data(), work.bz.data(), b_vertex_count,
                            rotate(frame.rotation, b.centroid) + frame.translation};
  return frame;
}

// Stage 2: the face axes of A, then of B; the reference face is the best-separating one.
struct ReferenceFace {
  bool is_a = true;
  int face = -1;
  double separation = -kInfinity;  // <= 0: the face axes' depth is -separation [m]
  Eigen::Vector3d normal;          // working frame
  double offset = 0.0;
};

// False when a face axis separates the bodies (or no reference face exists).
bool findReferenceFace(const ConvexContactShape& a, const ConvexContactShape& b, const WorkingFrame& frame,
                       Scratch& work, ReferenceFace& reference) {
  const FaceResult a_face =
      bestFace(a.face_normals, a.face_offsets.data(), frame.b_points, -kInfinity, work.upper_bounds);
  if (a_face.separation > 0.0) return false;
  const int b_face_count = b.faceCount();
  work.b_normals.resize(b_face_count);
  work.b_offsets.resize(b_face_count);
  for (int f = 0; f < b_face_count; ++f) {
    work.b_normals[f] = rotate(frame.rotation, b.face_normals[f]);
    work.b_offsets[f] = b.face_offsets[f] + work.b_normals[f].dot(frame.translation);
  }
  const FaceResult b_face = bestFace(work.b_normals, work.b_offsets.data(), frame.a_points,
                                     a_face.separation + kFaceBias_m, work.upper_bounds);
  if (b_face.separation > 0.0) return false;

  reference.is_a = !(b_face.face >= 0 && b_face.separation > a_face.separation + kFaceBias_m);
  reference.separation = reference.is_a ? a_face.separation : b_face.separation;
  reference.face = reference.is_a ? a_face.face : b_face.face;
  if (!(reference.separation <= 0.0) || reference.face < 0) return false;  // also rejects NaN
  reference.normal = reference.is_a ? a.face_normals[reference.face] : work.b_normals[reference.face];
  reference.offset = reference.is_a ? a.face_offsets[reference.face] : work.b_offsets[reference.face];
  return true;
}

// No face separates; an edge pair still might. The edge search only looks at pairs within
// `reach` (the face depth) of each other, so it finds a separating pair only if the gap is
// below `reach`. A found contact certifies that (two points, one in each body, closer than
// `reach`); without one, libccd's MPR (allocation-free) decides.
bool bodiesOverlap(const PointSet& a_points, const PointSet& b_points) {
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = ccdSupport;
  ccd.support2 = ccdSupport;
  ccd.center1 = ccdCenter;
  ccd.center2 = ccdCenter;
  ccd.max_iterations = 100;
  ccd.mpr_tolerance = 1e-12;
  return ccdMPRIntersect(&a_points, &b_points, &ccd) != 0;
}

// Stage 3: the edges that can still beat the face axes. If an edge-edge axis gives the
// exact depth D, its witness points pA in A and pB in B are the closest points of the two
// edges, |pA - pB| = D, and D <= `reach` (the face axes' depth). Hence only edges that come
// within `reach` of the other body's box and of the overlap slab (A and B lie on either side
// of the reference plane and its offset by the face separation), and only pairs whose
// bounding spheres come within `reach`, can beat the face axes.
struct EdgeRegion {
  Eigen::Vector3d reference_normal;
  double reach;      // [m]
  double low, high;  // heights along the reference normal [m]
  Eigen::AlignedBox3d other_box;
};

// Reference body's edges meet [low - reach, high], the incident body's [low, high + reach].
EdgeRegion edgeRegion(const ReferenceFace& reference, bool for_a, const Eigen::AlignedBox3d& other_box) {
  const double reach = -reference.separation + kCullSlack_m;
  const double slab_high = reference.offset;
  const double slab_low = reference.offset + reference.separation;
  const bool is_reference_body = reference.is_a == for_a;
  EdgeRegion region;
  region.reference_normal = reference.normal;
  region.reach = reach;
  region.low = is_reference_body ? slab_low - reach : slab_low - kCullSlack_m;
  region.high = is_reference_body ? slab_high + kCullSlack_m : slab_high + reach;
  region.other_box = other_box;
  return region;
}

void keepEdges(const ConvexContactShape& shape, const PointSet& points, const std::vector<Eigen::Vector3d>& normals,
               double normal_sign, const Eigen::Matrix3d& to_working, const EdgeRegion& region,
               std::vector<unsigned char>& outcodes, std::vector<int>& surviving_edges, std::vector<KeptEdge>& kept) {
  // Outcodes (Cohen-Sutherland): an edge misses the region if both ends lie beyond the same
  // one of its eight bounding planes.
  const double reach = region.reach, low = region.low, high = region.high;
  const Eigen::Vector3d& reference_normal = region.reference_normal;
  const double min_x = region.other_box.min().x() - reach, max_x = region.other_box.max().x() + reach;
  const double min_y = region.other_box.min().y() - reach, max_y = region.other_box.max().y() + reach;
  const double min_z = region.other_box.min().z() - reach, max_z = region.other_box.max().z() + reach;
  outcodes.resize(points.count);
  for (int i = 0; i < points.count; ++i) {
    const double height = reference_normal.x() * points.x[i] + reference_normal.y() * points.y[i] +
                          reference_normal.z() * points.z[i];
    outcodes[i] = static_cast<unsigned char>(
        (height < low) | (height > high) << 1 | (points.x[i] < min_x) << 2 | (points.x[i] > max_x) << 3 |
        (points.y[i] < min_y) << 4 | (points.y[i] > max_y) << 5 | (points.z[i] < min_z) << 6 |
        (points.z[i] > max_z) << 7);
  }
  // Branch-free compaction of the surviving edges (the test is unpredictable).
  const int edge_count = static_cast<int>(shape.edges.size());
  surviving_edges.resize(edge_count);
  int surviving = 0;
  for (int e = 0; e < edge_count; ++e) {
    surviving_edges[surviving] = e;
    surviving += (outcodes[shape.edge_ends[2 * e]] & outcodes[shape.edge_ends[2 * e + 1]]) == 0;
  }
  kept.clear();
  for (int k = 0; k < surviving; ++k) {
    const int e = surviving_edges[k];
    const ConvexContactShape::Edge& edge = shape.edges[e];
    const Eigen::Vector3d p0 = points.point(edge.vertex0), p1 = points.point(edge.vertex1);
    kept.push_back({e, p0, p1 - p0, 0.5 * (p0 + p1), edge.half_length_m, normal_sign * normals[edge.face0],
                    normal_sign * normals[edge.face1], rotate(to_working, edge.normals_cross)});
  }
}

// Stage 4: the best-separating edge pair among the kept edges (Gauss-map pruned).
struct EdgePair {
  double separation = -kInfinity;
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();  // outward from A, towards B
  int edge_a = -1, edge_b = -1;
};

EdgePair bestEdgePair(const std::vector<KeptEdge>& kept_a_edges, const std::vector<KeptEdge>& kept_b_edges,
                      double reach) {
  EdgePair best;
  for (const KeptEdge& kb : kept_b_edges) {
    const Eigen::Vector3d& c = kb.normal0;
    const Eigen::Vector3d& d = kb.normal1;
    const Eigen::Vector3d& dxc = kb.normals_cross;
    const double b_length2 = kb.direction.squaredNorm();
    for (const KeptEdge& ka : kept_a_edges) {
      // Gauss-map test: do arc (a0, a1) of A and arc (-b0, -b1) of B cross?
      const double cba = c.dot(ka.normals_cross), dba = d.dot(ka.normals_cross);
      if (cba * dba >= 0.0) continue;
      const double sphere_reach = ka.radius + kb.radius + reach;
      if ((ka.midpoint - kb.midpoint).squaredNorm() > sphere_reach * sphere_reach) continue;
      const Eigen::Vector3d& na0 = ka.normal0;
      const Eigen::Vector3d& na1 = ka.normal1;
      const double adc = na0.dot(dxc), bdc = na1.dot(dxc);
      if (adc * bdc >= 0.0 || cba * bdc <= 0.0) continue;
      Eigen::Vector3d axis = ka.direction.cross(kb.direction);
      const double length2 = axis.squaredNorm();
      if (!(length2 > 1e-12 * ka.direction.squaredNorm() * b_length2)) continue;  // parallel edges
      axis /= std::sqrt(length2);
      if (axis.dot(na0 + na1) < 0.0) axis = -axis;
      const double separation = axis.dot(kb.start - ka.start);
      if (separation > best.separation) {
        best.separation = separation;
        best.axis = axis;
        best.edge_a = ka.index;
        best.edge_b = kb.index;
      }
    }
  }
  return best;
}

// Stage 5a: the single contact of an edge-edge axis (0 when the edges are apart and the
// bodies do not overlap).
int edgeContact(const ConvexContactShape& a, const ConvexContactShape& b, const Eigen::Isometry3d& pose_a,
                const WorkingFrame& frame, const EdgePair& pair, double reach, ContactPoint* out) {
  const ConvexContactShape::Edge& a_edge = a.edges[pair.edge_a];
  const ConvexContactShape::Edge& b_edge = b.edges[pair.edge_b];
  Eigen::Vector3d closest_a, closest_b;
  closestPointsOfSegments(frame.a_points.point(a_edge.vertex0), frame.a_points.point(a_edge.vertex1),
                          frame.b_points.point(b_edge.vertex0), frame.b_points.point(b_edge.vertex1), closest_a,
                          closest_b);
  if ((closest_a - closest_b).norm() > reach && !bodiesOverlap(frame.a_points, frame.b_points)) return 0;
  const Eigen::Vector3d position = 0.5 * (closest_a + closest_b);
  out[0].position = pose_a * position;
  out[0].normal = pose_a.linear() * (-pair.axis);
  out[0].depth_m = -pair.separation;
  return 1;
}

// Stage 5b, face contact: the incident face of the other body is the most anti-parallel one
// among the faces at its deepest vertex.
int incidentFace(const ConvexContactShape& incident_shape, int deepest_vertex,
                 const std::vector<Eigen::Vector3d>& incident_normals, const Eigen::Vector3d& reference_normal) {
  int incident_face = -1;
  double most_opposed = kInfinity;
  for (int k = incident_shape.vertex_face_begin[deepest_vertex];
       k < incident_shape.vertex_face_begin[deepest_vertex + 1]; ++k) {
    const int f = incident_shape.vertex_faces[k];
    const double alignment = incident_normals[f].dot(reference_normal);
    if (alignment < most_opposed) {
      most_opposed = alignment;
      incident_face = f;
    }
  }
  return incident_face;
}

// The incident face's polygon clipped by the side planes of the reference face (into
// work.polygon).
void clipIncidentFace(const ConvexContactShape& reference_shape, const PointSet& reference_points,
                      const ReferenceFace& reference, const ConvexContactShape& incident_shape,
                      const PointSet& incident_points, int incident_face, Scratch& work) {
  std::vector<Eigen::Vector3d>& polygon = work.polygon;
  std::vector<Eigen::Vector3d>& clipped = work.clipped;
  polygon.clear();
  for (int k = incident_shape.face_begin[incident_face]; k < incident_shape.face_begin[incident_face + 1]; ++k) {
    polygon.push_back(incident_points.point(incident_shape.face_vertices[k]));
  }
  const int reference_begin = reference_shape.face_begin[reference.face];
  const int reference_end = reference_shape.face_begin[reference.face + 1];
  for (int k = reference_begin; k < reference_end && !polygon.empty(); ++k) {
    const Eigen::Vector3d from = reference_points.point(reference_shape.face_vertices[k]);
    const Eigen::Vector3d to =
        reference_points.point(reference_shape.face_vertices[k + 1 < reference_end ? k + 1 : reference_begin]);
    Eigen::Vector3d side = (to - from).cross(reference.normal);  // outward side-plane normal
    const double side_length = side.norm();
    if (!(side_length > 1e-12)) continue;  // degenerate (repeated) reference vertex
    side /= side_length;
    const double side_offset = side.dot(from);
    clipped.clear();
    const int size = static_cast<int>(polygon.size());
    for (int i = 0; i < size; ++i) {
      const Eigen::Vector3d& p = polygon[i];
      const Eigen::Vector3d& q = polygon[(i + 1) % size];
      const double dp = side.dot(p) - side_offset, dq = side.dot(q) - side_offset;
      if (dp <= 0.0) clipped.push_back(p);
      if ((dp < 0.0 && dq > 0.0) || (dp > 0.0 && dq < 0.0)) {
        clipped.push_back(p + (dp / (dp - dq)) * (q - p));
      }
    }
    polygon.swap(clipped);
  }
}

int faceContact(const ConvexContactShape& a, const ConvexContactShape& b, const Eigen::Isometry3d& pose_a,
                const WorkingFrame& frame, const ReferenceFace& reference, int max_contacts, Scratch& work,
                ContactPoint* out) {
  const double exact_depth_m = -reference.separation;
  const ConvexContactShape& reference_shape = reference.is_a ? a : b;
  const ConvexContactShape& incident_shape = reference.is_a ? b : a;
  const PointSet& reference_points = reference.is_a ? frame.a_points : frame.b_points;
  const PointSet& incident_points = reference.is_a ? frame.b_points : frame.a_points;
  const std::vector<Eigen::Vector3d>& incident_normals = reference.is_a ? work.b_normals : a.face_normals;
  const Eigen::Vector3d& reference_normal = reference.normal;
  const int deepest_vertex = argMinProjection(incident_points, reference_normal);
  const int incident_face = incidentFace(incident_shape, deepest_vertex, incident_normals, reference_normal);
  clipIncidentFace(reference_shape, reference_points, reference, incident_shape, incident_points, incident_face, work);

  // Tangent basis of the reference plane, for the area-keeping reduction.
  const Eigen::Vector3d tangent_u = reference_normal.unitOrthogonal();
  const Eigen::Vector3d tangent_v = reference_normal.cross(tangent_u);
  std::vector<CandidatePoint>& candidates = work.candidates;
  candidates.clear();
  const double keep_tolerance_m = 1e-9;
  for (const Eigen::Vector3d& p : work.polygon) {
    const double depth = reference.offset - reference_normal.dot(p);
    if (!(depth >= -keep_tolerance_m)) continue;
    const double clamped = std::clamp(depth, 0.0, exact_depth_m);
    candidates.push_back({p, clamped, tangent_u.dot(p), tangent_v.dot(p)});
  }
  if (candidates.empty()) {
    // No certificate of overlap from the clipping: either an edge pair farther apart
    // than `reach` separates the bodies, or clipping lost the contact (sliver faces).
    if (!bodiesOverlap(frame.a_points, frame.b_points)) return 0;
    // The single exact point.
    const Eigen::Vector3d p = incident_points.point(deepest_vertex);
    candidates.push_back({p, exact_depth_m, tangent_u.dot(p), tangent_v.dot(p)});
  }
  const double scale_m = (reference_shape.bounds.sizes().norm() + incident_shape.bounds.sizes().norm());
  reduceManifold(candidates, max_contacts, scale_m, work.chosen);

  const Eigen::Vector3d normal_world = pose_a.linear() * (reference.is_a ? -reference_normal : reference_normal);
  int written = 0;
  for (int index : work.chosen) {
    const CandidatePoint& point = candidates[index];
    // Midway between the incident point and its projection on the reference plane.
    out[written].position = pose_a * (point.position + (0.5 * point.depth_m) * reference_normal);
    out[written].normal = normal_world;
    out[written].depth_m = point.depth_m;
    ++written;
  }
  return written;
}

}  // namespace

// Pipeline: quick rejection by bounding boxes -> working frame -> face axes (reference face)
// -> edge culling -> best edge pair -> the edge contact, or the reference/incident face
// clipping and its reduced manifold.
int convexContacts(const ConvexContactShape& a, const Eigen::Isometry3d& pose_a,
                   const ConvexContactShape& b, const Eigen::Isometry3d& pose_b,
                   int max_contacts, ContactPoint* out) {
  if (max_contacts < 1 || out == nullptr) {
    throw GeometryError("convexContacts: max_contacts must be >= 1 with a non-null output, got " +
                        std::to_string(max_contacts));
  }
  if (!pose_a.matrix().allFinite() || !pose_b.matrix().allFinite()) {
    throw GeometryError("convexContacts: pose_a or pose_b is not finite");
  }
  if (a.vertexCount() < 4 || b.vertexCount() < 4 || a.faceCount() < 4 || b.faceCount() < 4) {
    throw GeometryError("convexContacts: a ConvexContactShape is empty (not assigned)");
  }
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  relativePose(pose_a, pose_b, rotation, translation);
  if (faceSeparatesBoxes(a, b, rotation, translation)) return 0;
  Scratch& work = scratch();
  const WorkingFrame frame = expressInFrameOfA(a, rotation, translation, b, work);
  ReferenceFace reference;
  if (!findReferenceFace(a, b, frame, work, reference)) return 0;

  keepEdges(a, frame.a_points, a.face_normals, 1.0, Eigen::Matrix3d::Identity(),
            edgeRegion(reference, /*for_a=*/true, frame.b_bounds), work.outcodes_a, work.surviving_edges,
            work.kept_a_edges);
  if (!work.kept_a_edges.empty()) {
    keepEdges(b, frame.b_points, work.b_normals, -1.0, frame.rotation,
              edgeRegion(reference, /*for_a=*/false, a.bounds), work.outcodes_b, work.surviving_edges,
              work.kept_b_edges);
  } else {
    work.kept_b_edges.clear();
  }
  const double reach = -reference.separation + kCullSlack_m;
  const EdgePair edges = bestEdgePair(work.kept_a_edges, work.kept_b_edges, reach);
  if (edges.separation > 0.0) return 0;
  if (edges.edge_a >= 0 && edges.separation > reference.separation + kEdgeBias_m) {
    return edgeContact(a, b, pose_a, frame, edges, reach, out);
  }
  return faceContact(a, b, pose_a, frame, reference, max_contacts, work, out);
}

}  // namespace deepbin
