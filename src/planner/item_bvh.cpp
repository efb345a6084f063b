// The FCL item model shared by the planner's collision checks.
#include "planner/item_bvh.hpp"

#include "geometry/mesh.hpp"

#include <stdexcept>
#include <vector>

namespace deepbin {

std::shared_ptr<ItemBvh> buildItemBvh(const ItemModel& item, const std::string& owner) {
  std::vector<fcl::Vector3d> vertices;
  std::vector<fcl::Triangle> triangles;
  for (const ItemPart& part : item.parts) {
    // The hull is in the item frame for every shape (never apply pose_in_item to it).
    const TriangleMesh surface = part.hull.surface();
    const std::size_t base = vertices.size();
    for (const Eigen::Vector3d& v : surface.vertices) vertices.push_back(v);
    for (const Eigen::Vector3i& t : surface.triangles) {
      triangles.emplace_back(base + static_cast<std::size_t>(t.x()), base + static_cast<std::size_t>(t.y()),
                             base + static_cast<std::size_t>(t.z()));
    }
  }
  if (triangles.empty()) {
    throw std::invalid_argument(owner + ": item '" + item.name + "' has no part hull triangles to collide with");
  }
  requireFinite(vertices, owner + ": item '" + item.name + "' hull vertices");
  auto model = std::make_shared<ItemBvh>();
  if (model->beginModel(static_cast<int>(triangles.size()), static_cast<int>(vertices.size())) != fcl::BVH_OK ||
      model->addSubModel(vertices, triangles) != fcl::BVH_OK || model->endModel() != fcl::BVH_OK) {
    throw std::runtime_error(owner + ": FCL refused the BVH of item '" + item.name + "' (" +
                             std::to_string(triangles.size()) + " triangles)");
  }
  model->computeLocalAABB();
  return model;
}

}  // namespace deepbin
