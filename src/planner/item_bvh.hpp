// The FCL model of a catalog item for the planner's collision checks (the sweep check and
// the seed_code check): one OBB BVH of the triangulated hulls of all its parts, item frame.
// Internal to src/planner (it exposes FCL types).
#pragma once

#include "catalog/catalog.hpp"

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/math/bv/OBB.h>

#include <memory>
#include <string>

namespace deepbin {

/// OBB and not OBBRSS: see gripper_collision.cpp's file comment.
using ItemBvh = fcl::BVHModel<fcl::OBBd>;

/// The BVH of `item`'s part hulls. Throws std::invalid_argument (messages start with
/// `owner`) for an item without triangles or with non-finite vertices, std::runtime_error
/// when FCL refuses the model.
std::shared_ptr<ItemBvh> buildItemBvh(const ItemModel& item, const std::string& owner);

}  // namespace deepbin
