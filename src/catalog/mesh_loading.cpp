// Reading mesh files with assimp into scaled, validated objects, the manifold check and the
// objects' convex parts (qhull); shared by the mesh importer and the URDF importer.
#include "catalog/mesh_loading.hpp"

#include "geometry/convex_hull.hpp"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <unordered_map>

namespace fs = std::filesystem;

namespace deepbin::detail {
namespace {

void collectObjects(const fs::path& file, const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent_transform,
                    std::vector<MeshObject>& out) {
  const aiMatrix4x4 transform = parent_transform * node->mTransformation;
  if (node->mNumMeshes > 0) {
    MeshObject object;
    object.name = node->mName.length > 0 ? node->mName.C_Str() : "object " + std::to_string(out.size());
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
      const aiMesh* mesh = scene->mMeshes[node->mMeshes[m]];
      const int first = static_cast<int>(object.mesh.vertices.size());
      for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
        const aiVector3D p = transform * mesh->mVertices[v];
        object.mesh.vertices.emplace_back(p.x, p.y, p.z);
      }
      for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
        const aiFace& face = mesh->mFaces[f];
        if (face.mNumIndices < 3 || !face.mIndices) continue;  // points and lines carry no surface
        for (unsigned i = 0; i < face.mNumIndices; ++i) {
          if (face.mIndices[i] >= mesh->mNumVertices) {
            fail(file, "face " + std::to_string(f) + " refers to vertex " + std::to_string(face.mIndices[i]) +
                           " of " + std::to_string(mesh->mNumVertices));
          }
        }
        for (unsigned k = 1; k + 1 < face.mNumIndices; ++k) {  // a fan over the polygon
          object.mesh.triangles.emplace_back(first + static_cast<int>(face.mIndices[0]),
                                             first + static_cast<int>(face.mIndices[k]),
                                             first + static_cast<int>(face.mIndices[k + 1]));
        }
      }
    }
    out.push_back(std::move(object));
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) collectObjects(file, scene, node->mChildren[c], transform, out);
}

/// assimp 5.2 loops forever on a PLY file whose header never ends (found by fuzz_mesh_ply):
/// true when an "end_header" line appears within the first 1 MiB.
bool plyHeaderIsTerminated(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::string head(1 << 20, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  for (std::size_t at = head.find("\nend_header"); at != std::string::npos; at = head.find("\nend_header", at + 1)) {
    const std::size_t end = at + 11;
    if (end == head.size() || head[end] == '\n' || head[end] == '\r' || head[end] == ' ') return true;
  }
  return false;
}

}  // namespace

const std::set<std::string>& meshExtensions() {
  static const std::set<std::string> extensions = {".obj", ".stl", ".ply", ".off", ".dae",
                                                   ".gltf", ".glb", ".fbx", ".3ds"};
  return extensions;
}

std::string lowercaseExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

void fail(const fs::path& file, const std::string& problem) {
  throw CatalogError(file.string() + ": " + problem);
}

/// Edges not shared by exactly two (non-degenerate) triangles. Vertices at the same position
/// count as one: assimp keeps vertices with different normals apart (STL stores every
/// facet's own three vertices and its normal), which would make every closed STL look open.
std::size_t countNonManifoldEdges(const TriangleMesh& mesh) {
  std::map<std::array<double, 3>, int> first_at_position;
  std::vector<int> welded(mesh.vertices.size());
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    const Eigen::Vector3d& p = mesh.vertices[v];
    welded[v] = first_at_position.emplace(std::array<double, 3>{p.x(), p.y(), p.z()}, static_cast<int>(v)).first->second;
  }
  std::unordered_map<std::uint64_t, int> uses;
  uses.reserve(mesh.triangles.size() * 3);
  for (const auto& triangle : mesh.triangles) {
    const Eigen::Vector3i t(welded[static_cast<std::size_t>(triangle[0])], welded[static_cast<std::size_t>(triangle[1])],
                            welded[static_cast<std::size_t>(triangle[2])]);
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint64_t>(std::min(t[k], t[(k + 1) % 3]));
      const auto b = static_cast<std::uint64_t>(std::max(t[k], t[(k + 1) % 3]));
      ++uses[(a << 32) | b];
    }
  }
  return static_cast<std::size_t>(
      std::count_if(uses.begin(), uses.end(), [](const auto& entry) { return entry.second != 2; }));
}

std::vector<Eigen::Vector3d> usedVertices(const TriangleMesh& mesh) {
  std::vector<char> used(mesh.vertices.size(), 0);
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) used[static_cast<std::size_t>(t[k])] = 1;
  std::vector<Eigen::Vector3d> points;
  for (std::size_t i = 0; i < used.size(); ++i)
    if (used[i]) points.push_back(mesh.vertices[i]);
  return points;
}

Eigen::Vector3f colorFromName(const std::string& name) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : name) h = (h ^ c) * 0x100000001b3ULL;
  const auto channel = [&](int shift) { return 0.3f + 0.6f * static_cast<float>((h >> shift) & 0xff) / 255.0f; };
  return Eigen::Vector3f(channel(0), channel(8), channel(16));
}


std::vector<MeshObject> loadMeshObjects(const fs::path& file, const Eigen::Vector3d& scale,
                                        const ImportOptions& options) {
  if (!fs::exists(file)) fail(file, "mesh file does not exist");
  if (!fs::is_regular_file(file)) fail(file, "not a regular file");
  const std::string ext = lowercaseExtension(file);
  if (!meshExtensions().count(ext)) fail(file, "unknown mesh format '" + ext + "' (use .obj, .stl, .ply, ...)");
  if (fs::file_size(file) == 0) fail(file, "empty mesh (the file is empty, no triangles)");
  if (!scale.allFinite() || (scale.array() <= 0.0).any()) {
    std::ostringstream problem;
    problem << "mesh scale must be positive, got " << scale.transpose();
    fail(file, problem.str());
  }
  if (ext == ".ply" && !plyHeaderIsTerminated(file)) {
    fail(file, "cannot read mesh: malformed PLY, no 'end_header' line in the first 1 MiB (not a PLY or a truncated header)");
  }
  Assimp::Importer importer;
  // No aiProcess_Triangulate: on malformed faces (a PLY found by fuzz_mesh_ply) it reaches an
  // ai_assert that aborts the process; collectObjects fans polygons into triangles instead.
  const aiScene* scene = importer.ReadFile(file.string(), aiProcess_JoinIdenticalVertices);
  if (!scene) fail(file, std::string("cannot read mesh: ") + importer.GetErrorString());
  std::vector<MeshObject> objects;
  if (scene->mRootNode) collectObjects(file, scene, scene->mRootNode, aiMatrix4x4(), objects);
  objects.erase(std::remove_if(objects.begin(), objects.end(),
                               [](const MeshObject& o) { return o.mesh.triangles.empty(); }),
                objects.end());
  std::size_t triangle_count = 0;
  for (const auto& object : objects) triangle_count += object.mesh.triangles.size();
  if (triangle_count == 0) fail(file, "empty mesh (no triangles)");
  if (triangle_count > options.max_triangles) {
    fail(file, "too many triangles: " + std::to_string(triangle_count) + " > max_triangles " +
                   std::to_string(options.max_triangles));
  }
  for (auto& object : objects) {
    for (std::size_t v = 0; v < object.mesh.vertices.size(); ++v) {
      const Eigen::Vector3d& p = object.mesh.vertices[v];
      if (!p.allFinite()) {
        std::ostringstream problem;
        problem << "vertex " << v << " of object '" << object.name << "' is not finite (" << p.transpose() << ")";
        fail(file, problem.str());
      }
      object.mesh.vertices[v] = p.cwiseProduct(scale);
    }
  }
  return objects;
}

void requireManifoldIfSingle(const fs::path& file, const std::vector<MeshObject>& objects,
                             const ImportOptions& options) {
  if (objects.size() != 1 || options.allow_non_manifold) return;
  const std::size_t bad_edges = countNonManifoldEdges(objects.front().mesh);
  if (bad_edges > 0) {
    fail(file, "non-manifold mesh: " + std::to_string(bad_edges) +
                   " edges are not shared by exactly 2 triangles (set allow_non_manifold to use its hull)");
  }
}

std::vector<ItemPart> convexPartsOf(const fs::path& file, const std::vector<MeshObject>& objects,
                                    const Eigen::Isometry3d& pose) {
  const bool moved = !pose.matrix().isIdentity(0.0);
  std::vector<ItemPart> parts;
  for (const auto& object : objects) {
    ItemPart part;
    part.shape = ItemPart::Shape::Convex;
    std::vector<Eigen::Vector3d> points = usedVertices(object.mesh);
    if (moved) {
      for (auto& p : points) p = pose * p;
    }
    try {
      part.hull = convexHull(points, file.string() + " object '" + object.name + "'");
      // The mass integral refuses a hull with no volume: find it here, where the file is known.
      (void)massPropertiesOfClosedMesh(part.hull.surface(), 1.0);
    } catch (const GeometryError& error) {
      fail(file, std::string("degenerate (flat) geometry: ") + error.what());
    }
    parts.push_back(std::move(part));
  }
  return parts;
}

}  // namespace deepbin::detail
