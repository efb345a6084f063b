// Small inline scenes for the planner tests: box items, synthetic grasps with known p_g,
// and poses in the crate frame.
#pragma once

#include "catalog/catalog.hpp"
#include "catalog/primitive_parts.hpp"
#include "graspdb/grasp.hpp"
#include "mdp/pile_types.hpp"

#include <string>
#include <vector>

namespace deepbin::test {

inline ItemModel boxItem(const std::string& name, const Eigen::Vector3d& size_m) {
  return assembleItem(name, "box", {makeBoxPart(size_m)}, 500.0, Eigen::Vector3f(0.5f, 0.5f, 0.5f));
}

/// A grasp through the item's centre along `axis` (item frame), `width_m` apart.
inline Grasp centredGrasp(const Eigen::Vector3d& axis, double width_m, double p_grasp,
                          const Eigen::Vector3d& center_m = Eigen::Vector3d::Zero()) {
  Grasp g;
  g.axis = axis.normalized();
  g.center_m = center_m;
  g.width_m = width_m;
  g.contact1_m = center_m - 0.5 * width_m * g.axis;
  g.contact2_m = center_m + 0.5 * width_m * g.axis;
  g.normal1 = -g.axis;
  g.normal2 = g.axis;
  g.ferrari_canny = p_grasp / 90.0;
  g.p_grasp = p_grasp;
  return g;
}

inline ItemPose poseAt(int item_id, const Eigen::Vector3d& position_m,
                       const Eigen::Quaterniond& orientation = Eigen::Quaterniond::Identity()) {
  ItemPose p;
  p.item_id = item_id;
  p.position_m = position_m;
  p.orientation = orientation;
  return p;
}

inline PileState pileOf(std::vector<ItemPose> items, std::int64_t episode_id = 0, int step_index = 0) {
  PileState s;
  s.episode_id = episode_id;
  s.step_index = step_index;
  s.items = std::move(items);
  return s;
}

inline double degrees(double deg) { return deg * M_PI / 180.0; }

}  // namespace deepbin::test
