// FCL collision check of top-down grasps: OBB BVHs of the items, box sweeps of the gripper,
// a dynamic AABB tree over the pile's items, the crate slabs tested first.
// Why OBB and not OBBRSS: FCL 0.7 has no exact OBBRSS bound of a Box, so every box-vs-mesh
// query fitted one by an eigen-decomposition of its corners (60% of the time); the OBB
// specialisation is exact, its mesh-shape traversal does not copy the mesh either, and the
// check ran 2.2x faster with identical results.
#include "planner/gripper_collision.hpp"
#include "planner/item_bvh.hpp"

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/math/bv/OBB.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace deepbin {
namespace {

// User data of the broadphase objects: the gripper parts carry 0 (null), the item in slot s
// carries s + 1.
std::intptr_t slotTag(std::size_t slot) { return static_cast<std::intptr_t>(slot) + 1; }

// Early outs: before FCL's narrowphase tests a gripper part against an item (its BVH) or a
// crate slab, the part's box and the item's root OBB / the slab are tested for separation
// (fcl::OBB::overlap, the 15-axis test, itself conservative by 1e-6). Each box is grown by
// this margin, so a pair is skipped only when it is at least that far apart, where FCL's
// narrowphase (tolerances ~1e-6 m) also reports no collision: the answers are those of the
// narrowphase alone, without constructing its traversal for ~80% of the pairs.
constexpr double kPrefilterMarginM = 1e-5;

/// The box of half extents `half` at `pose` (centre and axes), grown by kPrefilterMarginM.
fcl::OBBd grownBounds(const fcl::Transform3d& pose, const Eigen::Vector3d& half, double margin_m = kPrefilterMarginM) {
  fcl::OBBd bounds;
  bounds.axis = pose.linear();
  bounds.To = pose.translation();
  bounds.extent = (half + Eigen::Vector3d::Constant(margin_m)).cwiseMax(0.0);
  return bounds;
}

void requireNonNegativeFinite(double value, const char* field) {
  if (!(value >= 0.0) || !std::isfinite(value)) {
    std::ostringstream message;
    message << "GripperCheckConfig." << field << " must be finite and >= 0, got " << value;
    throw std::invalid_argument(message.str());
  }
}

/// Extends the z-range of a gripper-frame box upward by `rise_m` (a vertical sweep).
void sweepUp(const GripperBox& box, double rise_m, Eigen::Vector3d& center, Eigen::Vector3d& size) {
  const double lo = box.center_m.z() - 0.5 * box.size_m.z();
  const double hi = box.center_m.z() + 0.5 * box.size_m.z() + rise_m;
  center = Eigen::Vector3d(box.center_m.x(), box.center_m.y(), 0.5 * (lo + hi));
  size = Eigen::Vector3d(box.size_m.x(), box.size_m.y(), hi - lo);
}

/// The x-range union of the same finger at two openings (the closing sweep).
void sweepAlongX(const GripperBox& open, const GripperBox& closed, Eigen::Vector3d& center, Eigen::Vector3d& size) {
  const double lo = std::min(open.center_m.x() - 0.5 * open.size_m.x(), closed.center_m.x() - 0.5 * closed.size_m.x());
  const double hi = std::max(open.center_m.x() + 0.5 * open.size_m.x(), closed.center_m.x() + 0.5 * closed.size_m.x());
  center = Eigen::Vector3d(0.5 * (lo + hi), closed.center_m.y(), closed.center_m.z());
  size = Eigen::Vector3d(hi - lo, closed.size_m.y(), closed.size_m.z());
}

}  // namespace

const char* toString(CheckMode mode) {
  switch (mode) {
    case CheckMode::Sweep: return "sweep";
    case CheckMode::SeedCode: return "seed_code";
  }
  return "?";
}

CheckMode parseCheckMode(const std::string& text) {
  if (text == "sweep") return CheckMode::Sweep;
  if (text == "seed_code") return CheckMode::SeedCode;
  throw std::invalid_argument("unknown check mode '" + text + "' (expected 'seed_code' or 'sweep')");
}

void GripperCheckConfig::validate() const {
  requireNonNegativeFinite(fingertip_below_center_m, "fingertip_below_center_m");
  requireNonNegativeFinite(approach_clearance_m, "approach_clearance_m");
  requireNonNegativeFinite(pregrasp_clearance_m, "pregrasp_clearance_m");
  if (!(approach_distance_m >= 0.0)) {  // +infinity (the full sweep) is allowed, NaN is not
    std::ostringstream message;
    message << "GripperCheckConfig.approach_distance_m must be >= 0 (or infinity: the full sweep), got "
            << approach_distance_m;
    throw std::invalid_argument(message.str());
  }
}

double GripperCollisionChecker::pregraspOpening(const ParallelJawGripper& gripper, const GripperCheckConfig& config,
                                                double closing_width_m) {
  const double closing = std::clamp(closing_width_m, 0.0, gripper.max_opening_m);
  return std::min(gripper.max_opening_m, closing + 2.0 * config.pregrasp_clearance_m);
}

const char* toString(GraspBlock block) {
  switch (block) {
    case GraspBlock::Free: return "free";
    case GraspBlock::TooWide: return "too wide";
    case GraspBlock::ApproachHitsOther: return "approach hits another item";
    case GraspBlock::ApproachHitsWall: return "approach hits the crate";
    case GraspBlock::ApproachHitsTarget: return "approach hits the target item";
    case GraspBlock::ClosingHitsOther: return "closing jaws hit another item";
    case GraspBlock::ClosingHitsWall: return "closing jaws hit the crate";
    case GraspBlock::WristHitsOther: return "wrist hits an item";
    case GraspBlock::WristHitsWall: return "wrist hits the crate";
    case GraspBlock::PushPathHitsWall: return "push path hits the crate";
  }
  return "unknown";
}

namespace {

/// gripperSweepBoxes for a gripper already validated (the checker's own copy, validated at
/// construction): the check runs this twice per pose, and validating a gripper twice per pose
/// cost 3% of the planner's time.
GripperSweepBoxes sweepBoxesOfValidGripper(const ParallelJawGripper& gripper, const GripperCheckConfig& config,
                                           const PlacedGrasp& grasp, double sweep_top_tip_z_m, double approach_opening_m) {
  const Eigen::Vector3d x_axis = grasp.rotation.col(0), y_axis = grasp.rotation.col(1), z_axis = grasp.rotation.col(2);
  if (!(z_axis.z() > 1e-6)) {
    std::ostringstream message;
    message << "gripperSweepBoxes: the approach axis (" << z_axis.transpose() << ") does not point up";
    throw std::invalid_argument(message.str());
  }
  const double opening = approach_opening_m < 0.0
                             ? GripperCollisionChecker::pregraspOpening(gripper, config, grasp.closing_width_m)
                             : std::clamp(approach_opening_m, 0.0, gripper.max_opening_m);
  const Eigen::Vector3d centre(grasp.x_m, grasp.y_m, grasp.depth_m);
  const Eigen::Vector3d tip = centre - config.fingertip_below_center_m * z_axis;
  // The fingertips' lowest corner below the tip centre (0 for a vertical gripper): it, not the
  // centre, must start above the sweep top.
  const double half_x = 0.5 * opening + gripper.finger_thickness_m, half_y = 0.5 * gripper.finger_width_m;
  const double lowest_z = tip.z() - std::abs(x_axis.z()) * half_x - std::abs(y_axis.z()) * half_y;
  const double rise = (sweep_top_tip_z_m - lowest_z) / z_axis.z();
  if (!(rise >= 0.0) || !std::isfinite(rise)) {
    std::ostringstream message;
    message << "gripperSweepBoxes: sweep top (z = " << sweep_top_tip_z_m
            << " m) is below the grasp's fingertips (z = " << lowest_z << " m)";
    throw std::invalid_argument(message.str());
  }
  const auto open = gripper.collisionBoxesOfValid(opening);
  const auto closed = gripper.collisionBoxesOfValid(std::clamp(grasp.closing_width_m, 0.0, gripper.max_opening_m));
  GripperSweepBoxes out;
  for (int b = 0; b < 3; ++b) sweepUp(open[b], rise, out.approach_center_m[b], out.approach_size_m[b]);
  for (int f = 0; f < 2; ++f) sweepAlongX(open[f], closed[f], out.closing_center_m[f], out.closing_size_m[f]);
  if (gripper.hasWrist()) {
    out.wrist_radius_m = 0.5 * gripper.wrist_diameter_m;
    out.wrist_length_m = gripper.wrist_length_m + rise;
    out.wrist_center_m = gripper.wristCenter() + Eigen::Vector3d(0.0, 0.0, 0.5 * rise);
  }
  out.gripper_to_crate.linear() = grasp.rotation;
  out.gripper_to_crate.translation() = tip;
  return out;
}

}  // namespace

GripperSweepBoxes gripperSweepBoxes(const ParallelJawGripper& gripper, const GripperCheckConfig& config,
                                    const PlacedGrasp& grasp, double sweep_top_tip_z_m, double approach_opening_m) {
  gripper.validate();
  return sweepBoxesOfValidGripper(gripper, config, grasp, sweep_top_tip_z_m, approach_opening_m);
}

Eigen::Matrix3d PushPose::rotation() const {
  Eigen::Matrix3d r;
  if (jaws_along_push) {
    r.col(0) = direction;
    r.col(1) = Eigen::Vector3d(-direction.y(), direction.x(), 0.0);
  } else {
    r.col(0) = Eigen::Vector3d(-direction.y(), direction.x(), 0.0);
    r.col(1) = -direction;
  }
  r.col(2) = Eigen::Vector3d::UnitZ();
  return r;
}

Eigen::Vector3d PushPose::directionInGripper() const {
  return jaws_along_push ? Eigen::Vector3d(Eigen::Vector3d::UnitX()) : Eigen::Vector3d(-Eigen::Vector3d::UnitY());
}

struct GripperCollisionChecker::Impl {
  std::vector<std::shared_ptr<ItemBvh>> item_models;  // per catalog item, item frame
  // Object pool per catalog item (an id may appear more than once in a malformed-but-legal state).
  std::vector<std::vector<std::unique_ptr<fcl::CollisionObjectd>>> item_object_pool;
  std::vector<fcl::CollisionObjectd*> slot_objects;   // current state, per slot
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> crate_objects;
  fcl::DynamicAABBTreeCollisionManagerd manager;
  double sweep_top_tip_z_m = 0.0;
  bool has_state = false;
  // Gripper sweep boxes, resized per query (3 approach, 2 closing), and the wrist cylinder.
  std::array<std::shared_ptr<fcl::Boxd>, 5> boxes;
  std::array<std::unique_ptr<fcl::CollisionObjectd>, 5> box_objects;
  std::shared_ptr<fcl::Cylinderd> wrist;
  std::unique_ptr<fcl::CollisionObjectd> wrist_object;
  fcl::CollisionRequestd request{1, false};
  fcl::CollisionResultd result;
  fcl::CollisionObjectd* last_blocker = nullptr;  // the item that blocked the last sweep (this state)
  // The early outs in front of FCL's narrowphase (kPrefilterMarginM): the root OBB of each
  // placed item and the crate slabs' boxes, grown by the margin; the slabs' boxes shrunk by it
  // (when a gripper box's core meets a slab's core the two overlap by at least the margin, a
  // collision without asking FCL's box-box contact routine).
  std::vector<fcl::OBBd> slot_bounds;
  std::vector<fcl::OBBd> crate_bounds;
  std::vector<fcl::OBBd> crate_cores;
};

/// A gripper part placed for a check: its FCL object and its boxes for the early outs.
struct GripperCollisionChecker::Part {
  fcl::CollisionObjectd* object = nullptr;
  fcl::OBBd bounds;               // its box (the wrist: the cylinder's box), grown by the margin
  std::optional<fcl::OBBd> core;  // its box shrunk by the margin; none for the wrist's cylinder
};

namespace {

struct BroadphaseQuery {
  fcl::CollisionRequestd* request;
  fcl::CollisionResultd* result;
  std::intptr_t ignored_tag;
  const fcl::OBBd* query_bounds;                  // the part's box, grown
  const std::vector<fcl::OBBd>* slot_bounds;      // per slot: the item's root OBB
  const fcl::CollisionObjectd* tested = nullptr;  // already tested, free of the object
  fcl::CollisionObjectd* hit = nullptr;           // the first item the object collides with
  std::uint64_t narrowphase_queries = 0;
};

std::intptr_t tagOf(const fcl::CollisionObjectd* object) {
  return reinterpret_cast<std::intptr_t>(object->getUserData());
}

bool onBroadphasePair(fcl::CollisionObjectd* a, fcl::CollisionObjectd* b, void* data) {
  auto* query = static_cast<BroadphaseQuery*>(data);
  // One of the two is the gripper box (null user data), the other a pile object.
  fcl::CollisionObjectd* pile_object = a->getUserData() == nullptr ? b : a;
  const std::intptr_t tag = tagOf(pile_object);
  if (tag == query->ignored_tag || pile_object == query->tested) return false;
  if (!query->query_bounds->overlap((*query->slot_bounds)[static_cast<std::size_t>(tag - 1)])) return false;
  query->result->clear();
  ++query->narrowphase_queries;
  fcl::collide(a, b, *query->request, *query->result);
  if (query->result->isCollision()) {
    query->hit = pile_object;
    return true;  // stop at the first collision
  }
  return false;
}

}  // namespace

GripperCollisionChecker::GripperCollisionChecker(const Catalog& catalog, const ParallelJawGripper& gripper,
                                                 const CrateConfig& crate, const GripperCheckConfig& config)
    : impl_(std::make_unique<Impl>()), gripper_(gripper), crate_(crate), config_(config) {
  gripper_.validate();
  config_.validate();
  if (!(crate_.inner_size_m > 0.0) || !(crate_.wall_m > 0.0) || !std::isfinite(crate_.inner_size_m) ||
      !std::isfinite(crate_.wall_m)) {
    std::ostringstream message;
    message << "GripperCollisionChecker: crate inner_size_m " << crate_.inner_size_m << " and wall_m "
            << crate_.wall_m << " must be positive and finite";
    throw std::invalid_argument(message.str());
  }
  impl_->item_models.reserve(catalog.items.size());
  for (const ItemModel& item : catalog.items) impl_->item_models.push_back(buildItemBvh(item, "GripperCollisionChecker"));
  impl_->item_object_pool.resize(catalog.items.size());

  // Crate slabs exactly as the simulator builds them: floor below z = 0, walls up to the rim.
  const double s = crate_.inner_size_m, w = crate_.wall_m;
  struct Slab { Eigen::Vector3d size, centre; };
  const Slab slabs[5] = {
      {{s + 2 * w, s + 2 * w, w}, {0, 0, -w / 2}},
      {{w, s + 2 * w, s}, {s / 2 + w / 2, 0, s / 2}},
      {{w, s + 2 * w, s}, {-s / 2 - w / 2, 0, s / 2}},
      {{s, w, s}, {0, s / 2 + w / 2, s / 2}},
      {{s, w, s}, {0, -s / 2 - w / 2, s / 2}},
  };
  for (const Slab& slab : slabs) {
    auto box = std::make_shared<fcl::Boxd>(slab.size.x(), slab.size.y(), slab.size.z());
    fcl::Transform3d pose = fcl::Transform3d::Identity();
    pose.translation() = slab.centre;
    auto object = std::make_unique<fcl::CollisionObjectd>(box, pose);
    object->computeAABB();
    impl_->crate_objects.push_back(std::move(object));
    impl_->crate_bounds.push_back(grownBounds(pose, 0.5 * slab.size));
    impl_->crate_cores.push_back(grownBounds(pose, 0.5 * slab.size, -kPrefilterMarginM));
  }
  for (std::size_t b = 0; b < impl_->boxes.size(); ++b) {
    impl_->boxes[b] = std::make_shared<fcl::Boxd>(0.01, 0.01, 0.01);
    impl_->box_objects[b] = std::make_unique<fcl::CollisionObjectd>(impl_->boxes[b]);
    impl_->box_objects[b]->setUserData(nullptr);
  }
  impl_->wrist = std::make_shared<fcl::Cylinderd>(0.01, 0.01);
  impl_->wrist_object = std::make_unique<fcl::CollisionObjectd>(impl_->wrist);
  impl_->wrist_object->setUserData(nullptr);
}

GripperCollisionChecker::~GripperCollisionChecker() = default;

void GripperCollisionChecker::setState(const PileState& state) {
  Impl& impl = *impl_;
  impl.has_state = false;
  impl.last_blocker = nullptr;
  impl.manager.clear();
  impl.slot_objects.clear();
  impl.slot_bounds.clear();
  std::vector<std::size_t> pool_used(impl.item_models.size(), 0);
  double pile_top_z = -std::numeric_limits<double>::infinity();
  std::vector<fcl::CollisionObjectd*> registered;
  // Defence in depth at the FCL boundary: FCL's AABB tree is only built from finite boxes of a
  // bounded world (a centre at 1e250 m crashed its bottom-up build), whatever the caller checked.
  const Eigen::AlignedBox3d workspace = crateWorkspace(crate_);
  for (std::size_t slot = 0; slot < state.items.size(); ++slot) {
    const ItemPose& pose = state.items[slot];
    if (pose.item_id < 0 || static_cast<std::size_t>(pose.item_id) >= impl.item_models.size()) {
      std::ostringstream message;
      message << "GripperCollisionChecker::setState: items[" << slot << "].item_id " << pose.item_id
              << " outside the catalog [0, " << impl.item_models.size() << ")";
      throw std::invalid_argument(message.str());
    }
    const double qn = pose.orientation.norm();
    if (!pose.position_m.allFinite() || !pose.orientation.coeffs().allFinite() || !(qn > 0.5 && qn < 1.5)) {
      std::ostringstream message;
      message << "GripperCollisionChecker::setState: items[" << slot << "] (id " << pose.item_id
              << ") has a bad pose: position " << pose.position_m.transpose() << ", quaternion (w x y z) "
              << pose.orientation.w() << " " << pose.orientation.vec().transpose();
      throw std::invalid_argument(message.str());
    }
    if (!workspace.contains(pose.position_m)) {
      std::ostringstream message;
      message << "GripperCollisionChecker::setState: items[" << slot << "] (id " << pose.item_id << ") at "
              << pose.position_m.transpose() << " m is outside the crate's workspace " << workspace.min().transpose()
              << " .. " << workspace.max().transpose() << " m";
      throw std::invalid_argument(message.str());
    }
    auto& pool = impl.item_object_pool[static_cast<std::size_t>(pose.item_id)];
    std::size_t& used = pool_used[static_cast<std::size_t>(pose.item_id)];
    if (used == pool.size()) {
      pool.push_back(std::make_unique<fcl::CollisionObjectd>(impl.item_models[static_cast<std::size_t>(pose.item_id)]));
    }
    fcl::CollisionObjectd* object = pool[used++].get();
    fcl::Transform3d tf = fcl::Transform3d::Identity();
    tf.linear() = pose.orientation.normalized().toRotationMatrix();
    tf.translation() = pose.position_m;
    object->setTransform(tf);
    object->computeAABB();
    if (!object->getAABB().min_.allFinite() || !object->getAABB().max_.allFinite()) {
      std::ostringstream message;
      message << "GripperCollisionChecker::setState: items[" << slot << "] (id " << pose.item_id
              << ") has a non-finite bounding box " << object->getAABB().min_.transpose() << " .. "
              << object->getAABB().max_.transpose();
      throw std::invalid_argument(message.str());
    }
    object->setUserData(reinterpret_cast<void*>(slotTag(slot)));
    const fcl::OBBd& root = impl.item_models[static_cast<std::size_t>(pose.item_id)]->getBV(0).bv;
    fcl::OBBd& bounds = impl.slot_bounds.emplace_back();
    bounds.axis = tf.linear() * root.axis;
    bounds.To = tf * root.To;
    bounds.extent = root.extent + Eigen::Vector3d::Constant(kPrefilterMarginM);
    pile_top_z = std::max(pile_top_z, object->getAABB().max_.z());
    impl.slot_objects.push_back(object);
    registered.push_back(object);
  }
  impl.manager.registerObjects(registered);
  impl.manager.setup();
  impl.sweep_top_tip_z_m = std::max(crate_.inner_size_m, pile_top_z) + config_.approach_clearance_m;
  impl.has_state = true;
}

double GripperCollisionChecker::sweepTopTipZ() const { return impl_->sweep_top_tip_z_m; }

GraspBlock GripperCollisionChecker::check(std::size_t target_slot, const PlacedGrasp& grasp) {
  Impl& impl = *impl_;
  if (!impl.has_state) throw std::logic_error("GripperCollisionChecker::check called before setState");
  if (target_slot >= impl.slot_objects.size()) {
    std::ostringstream message;
    message << "GripperCollisionChecker::check: target slot " << target_slot << " outside the state's "
            << impl.slot_objects.size() << " items";
    throw std::invalid_argument(message.str());
  }
  ++grasp_checks_;
  if (grasp.closing_width_m > gripper_.max_opening_m) return GraspBlock::TooWide;
  const double tip_z = grasp.depth_m - config_.fingertip_below_center_m * grasp.rotation(2, 2);
  // Full sweep from above the rim / pile, or (approach_distance_m) only the last stretch of it.
  const double sweep_top = std::max(tip_z, std::min(impl.sweep_top_tip_z_m, tip_z + config_.approach_distance_m));
  const double preshaped = pregraspOpening(gripper_, config_, grasp.closing_width_m);
  const GraspBlock first = checkAtOpening(target_slot, grasp, sweepBoxesOfValidGripper(gripper_, config_, grasp, sweep_top, preshaped));
  // Any pre-grasp opening between the pre-shaped one and the maximum is a valid command: when
  // the narrow one is blocked (e.g. by the target widening above the contacts), try fully open.
  if (first == GraspBlock::Free || !config_.retry_fully_open || preshaped >= gripper_.max_opening_m) return first;
  const GraspBlock fully_open =
      checkAtOpening(target_slot, grasp, sweepBoxesOfValidGripper(gripper_, config_, grasp, sweep_top, gripper_.max_opening_m));
  return fully_open == GraspBlock::Free ? GraspBlock::Free : first;
}

GripperCollisionChecker::Part GripperCollisionChecker::placeBox(std::size_t b, const Eigen::Isometry3d& gripper_to_crate,
                                                                const Eigen::Vector3d& center, const Eigen::Vector3d& size) {
  Impl& impl = *impl_;
  fcl::Boxd& box = *impl.boxes[b];
  box.side = size;
  box.computeLocalAABB();
  fcl::Transform3d tf = gripper_to_crate;
  tf.translation() += gripper_to_crate.linear() * center;
  impl.box_objects[b]->setTransform(tf);
  impl.box_objects[b]->computeAABB();
  return {impl.box_objects[b].get(), grownBounds(tf, 0.5 * size), grownBounds(tf, 0.5 * size, -kPrefilterMarginM)};
}

GripperCollisionChecker::Part GripperCollisionChecker::placeWrist(const Eigen::Isometry3d& gripper_to_crate,
                                                                  const Eigen::Vector3d& center, double radius,
                                                                  double length) {
  Impl& impl = *impl_;
  impl.wrist->radius = radius;
  impl.wrist->lz = length;
  impl.wrist->computeLocalAABB();
  fcl::Transform3d tf = gripper_to_crate;
  tf.translation() += gripper_to_crate.linear() * center;
  impl.wrist_object->setTransform(tf);
  impl.wrist_object->computeAABB();
  return {impl.wrist_object.get(), grownBounds(tf, Eigen::Vector3d(radius, radius, 0.5 * length)), std::nullopt};
}

bool GripperCollisionChecker::hitsCrate(const Part& part) {
  if (!config_.check_crate) return false;
  Impl& impl = *impl_;
  for (std::size_t k = 0; k < impl.crate_objects.size(); ++k) {
    const fcl::CollisionObjectd* slab = impl.crate_objects[k].get();
    if (!part.object->getAABB().overlap(slab->getAABB()) || !part.bounds.overlap(impl.crate_bounds[k])) continue;
    if (part.core && part.core->overlap(impl.crate_cores[k])) return true;
    impl.result.clear();
    ++narrowphase_queries_;
    fcl::collide(part.object, slab, impl.request, impl.result);
    if (impl.result.isCollision()) return true;
  }
  return false;
}

GraspBlock GripperCollisionChecker::againstPile(const Part& part, std::intptr_t ignored_tag, GraspBlock other,
                                                GraspBlock wall) {
  // The crate first: five box-box tests cost less than one box-mesh test, and 40% of the
  // blocked sweeps of a deep pile meet a wall.
  if (hitsCrate(part)) return wall;
  Impl& impl = *impl_;
  fcl::CollisionObjectd* object = part.object;
  // The item that blocked the last sweep first: the grasps of one item are checked one after
  // another, and what blocked one mostly blocks the next (which item blocks is not reported,
  // so the answer is the same in any order).
  fcl::CollisionObjectd* witness = impl.last_blocker;
  if (witness != nullptr && tagOf(witness) != ignored_tag && object->getAABB().overlap(witness->getAABB()) &&
      part.bounds.overlap(impl.slot_bounds[static_cast<std::size_t>(tagOf(witness) - 1)])) {
    impl.result.clear();
    ++narrowphase_queries_;
    fcl::collide(object, witness, impl.request, impl.result);
    if (impl.result.isCollision()) return other;
  }
  BroadphaseQuery query{&impl.request, &impl.result, ignored_tag, &part.bounds, &impl.slot_bounds, witness};
  impl.manager.collide(object, &query, &onBroadphasePair);
  narrowphase_queries_ += query.narrowphase_queries;
  if (query.hit == nullptr) return GraspBlock::Free;
  impl.last_blocker = query.hit;
  return other;
}

GraspBlock GripperCollisionChecker::checkAtOpening(std::size_t target_slot, const PlacedGrasp& grasp,
                                                   const GripperSweepBoxes& sweep) {
  Impl& impl = *impl_;
  (void)grasp;
  const std::intptr_t target_tag = slotTag(target_slot);
  fcl::CollisionObjectd* target = impl.slot_objects[target_slot];
  auto hits_target = [&](const Part& part) {
    fcl::CollisionObjectd* object = part.object;
    if (!object->getAABB().overlap(target->getAABB())) return false;
    impl.result.clear();
    ++narrowphase_queries_;
    fcl::collide(object, target, impl.request, impl.result);
    return impl.result.isCollision();
  };

  // 1. The open gripper swept down: against the pile (minus the target) and the crate. The
  // palm first: its 70 x 20 mm sweep meets what blocks a pose far more often than a finger's
  // 6 x 12 mm does, which halved the planner's instructions (the answer is the same in any
  // order; only which of "item" and "crate" a pose blocked by both reports can change).
  std::array<Part, 3> approach{};
  for (const std::size_t b : {std::size_t{2}, std::size_t{0}, std::size_t{1}}) {
    approach[b] = placeBox(b, sweep.gripper_to_crate, sweep.approach_center_m[b], sweep.approach_size_m[b]);
    const GraspBlock block = againstPile(approach[b], target_tag, GraspBlock::ApproachHitsOther, GraspBlock::ApproachHitsWall);
    if (block != GraspBlock::Free) return block;
  }
  // 2. The open gripper must come down beside the target, not through it.
  for (std::size_t b = 0; b < 3; ++b) {
    if (hits_target(approach[b])) return GraspBlock::ApproachHitsTarget;
  }
  // 3. The wrist stub above the palm, swept the same way: against everything.
  if (sweep.wrist_length_m > 0.0) {
    const Part wrist = placeWrist(sweep.gripper_to_crate, sweep.wrist_center_m, sweep.wrist_radius_m, sweep.wrist_length_m);
    const GraspBlock block = againstPile(wrist, target_tag, GraspBlock::WristHitsOther, GraspBlock::WristHitsWall);
    if (block != GraspBlock::Free) return block;
    if (hits_target(wrist)) return GraspBlock::WristHitsOther;
  }
  // 4. The closing fingers, from open to the contact width: against the pile and the crate.
  for (std::size_t f = 0; f < 2; ++f) {
    const Part finger = placeBox(3 + f, sweep.gripper_to_crate, sweep.closing_center_m[f], sweep.closing_size_m[f]);
    const GraspBlock block = againstPile(finger, target_tag, GraspBlock::ClosingHitsOther, GraspBlock::ClosingHitsWall);
    if (block != GraspBlock::Free) return block;
  }
  return GraspBlock::Free;
}

GraspBlock GripperCollisionChecker::checkPush(const PushPose& push) {
  Impl& impl = *impl_;
  if (!impl.has_state) throw std::logic_error("GripperCollisionChecker::checkPush called before setState");
  if (!push.tip_start_m.allFinite() || !push.direction.allFinite() || std::abs(push.direction.norm() - 1.0) > 1e-9 ||
      push.direction.z() != 0.0 || !(push.length_m > 0.0)) {
    std::ostringstream message;
    message << "GripperCollisionChecker::checkPush: bad push (start " << push.tip_start_m.transpose() << ", direction "
            << push.direction.transpose() << ", length " << push.length_m << ")";
    throw std::invalid_argument(message.str());
  }
  ++grasp_checks_;
  constexpr std::intptr_t kNoTag = std::numeric_limits<std::intptr_t>::min() + 1;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = push.rotation();
  pose.translation() = push.tip_start_m;
  const auto closed = gripper_.collisionBoxesOfValid(0.0);
  const double rise = std::max(0.0, impl.sweep_top_tip_z_m - push.tip_start_m.z());
  // 1. Lowered straight down to the start: against everything, the pushed item included.
  for (std::size_t b = 0; b < 3; ++b) {
    Eigen::Vector3d center, size;
    sweepUp(closed[b], rise, center, size);
    const GraspBlock block =
        againstPile(placeBox(b, pose, center, size), kNoTag, GraspBlock::ApproachHitsOther, GraspBlock::ApproachHitsWall);
    if (block != GraspBlock::Free) return block;
  }
  if (gripper_.hasWrist()) {
    const Eigen::Vector3d center = gripper_.wristCenter() + Eigen::Vector3d(0.0, 0.0, 0.5 * rise);
    const GraspBlock block = againstPile(placeWrist(pose, center, 0.5 * gripper_.wrist_diameter_m, gripper_.wrist_length_m + rise),
                                         kNoTag, GraspBlock::WristHitsOther, GraspBlock::WristHitsWall);
    if (block != GraspBlock::Free) return block;
  }
  // 2. The path: the closed gripper swept along the push (gripper -y) against the crate only.
  const Eigen::Vector3d along = push.directionInGripper();  // a unit gripper axis
  const Eigen::Vector3d grow = along.cwiseAbs() * push.length_m;
  for (std::size_t b = 0; b < 3; ++b) {
    const Eigen::Vector3d center = closed[b].center_m + 0.5 * push.length_m * along;
    if (hitsCrate(placeBox(b, pose, center, closed[b].size_m + grow))) return GraspBlock::PushPathHitsWall;
  }
  if (gripper_.hasWrist()) {
    // The wrist's path as its bounding box swept along the push.
    const Eigen::Vector3d center = gripper_.wristCenter() + 0.5 * push.length_m * along;
    const Eigen::Vector3d size(gripper_.wrist_diameter_m, gripper_.wrist_diameter_m, gripper_.wrist_length_m);
    if (hitsCrate(placeBox(3, pose, center, size + grow))) return GraspBlock::PushPathHitsWall;
  }
  return GraspBlock::Free;
}

}  // namespace deepbin
