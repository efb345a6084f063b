// Internal to deepbin_catalog: reading mesh files (assimp) into scaled, validated objects and
// their convex parts, shared by the plain mesh importer and the URDF importer.
#pragma once

#include "catalog/catalog.hpp"

#include <set>

namespace deepbin::detail {

/// One object of a mesh file (an assimp node with meshes), scaled to metres.
struct MeshObject {
  std::string name;
  TriangleMesh mesh;
};

const std::set<std::string>& meshExtensions();
std::string lowercaseExtension(const std::filesystem::path& path);
[[noreturn]] void fail(const std::filesystem::path& file, const std::string& problem);

/// Reads every object of `file` with at least one triangle, every vertex multiplied by
/// `scale`. Throws CatalogError naming the file: missing, unknown format, empty, too many
/// triangles (options.max_triangles), a vertex that is not finite, unreadable.
std::vector<MeshObject> loadMeshObjects(const std::filesystem::path& file, const Eigen::Vector3d& scale,
                                        const ImportOptions& options);

/// Edges not shared by exactly two triangles (vertices at the same position welded).
std::size_t countNonManifoldEdges(const TriangleMesh& mesh);

/// Refuses a single-object mesh with non-manifold edges unless options.allow_non_manifold.
void requireManifoldIfSingle(const std::filesystem::path& file, const std::vector<MeshObject>& objects,
                             const ImportOptions& options);

/// The vertices that some triangle uses.
std::vector<Eigen::Vector3d> usedVertices(const TriangleMesh& mesh);

/// One Shape::Convex part per object: the hull of its vertices moved by `pose` (item frame).
/// Throws CatalogError naming the file for flat geometry.
std::vector<ItemPart> convexPartsOf(const std::filesystem::path& file, const std::vector<MeshObject>& objects,
                                    const Eigen::Isometry3d& pose = Eigen::Isometry3d::Identity());

/// A stable colour from a name (items with no colour given).
Eigen::Vector3f colorFromName(const std::string& name);

}  // namespace deepbin::detail
