// The seed's collision check (a bug reproduced on purpose; see the header): fake item poses,
// the target and every earlier target at the origin, the open gripper at 11 backed-off poses.
#include "planner/seed_code_check.hpp"

#include "planner/item_bvh.hpp"

#include <fcl/geometry/shape/box.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>

#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace deepbin {

Eigen::Vector3d seedApproachAxis(const Eigen::Vector3d& jaw_axis) {
  const double norm = jaw_axis.norm();
  if (!std::isfinite(norm) || norm < 1e-9) {
    std::ostringstream message;
    message << "seedApproachAxis: unusable jaw axis (" << jaw_axis.transpose() << ")";
    throw std::invalid_argument(message.str());
  }
  const Eigen::Vector3d a = jaw_axis / norm;
  const Eigen::Vector3d x(a.y(), -a.x(), 0.0);
  // Dex-Net tests the norm for exactly 0; a near-vertical axis would give a noisy direction.
  if (x.norm() < 1e-12) return Eigen::Vector3d::UnitX();
  return x.normalized();
}

Eigen::Isometry3d seedFakeItemPose(const ItemPose& pose) {
  const Eigen::Quaterniond& q = pose.orientation;
  // Eigen's constructor takes (w, x, y, z): pybullet's (x, y, z, w) read as (w, x, y, z).
  const Eigen::Matrix3d wrong = Eigen::Quaterniond(q.x(), q.y(), q.z(), q.w()).normalized().toRotationMatrix();
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = wrong.transpose();
  out.translation() = -(wrong.transpose() * pose.position_m);
  return out;
}

Eigen::Isometry3d seedGripperInItem(const Grasp& grasp, double backoff_m, double fingertip_below_center_m) {
  const Eigen::Vector3d approach = seedApproachAxis(grasp.axis);
  const Eigen::Vector3d x = grasp.axis.normalized();
  const Eigen::Vector3d z = -approach;
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear().col(0) = x;
  out.linear().col(1) = z.cross(x);
  out.linear().col(2) = z;
  out.translation() = grasp.center_m + (fingertip_below_center_m - backoff_m) * approach;
  return out;
}

PlacedGrasp seedCodePlacedGrasp(const Grasp& grasp, const ItemPose& pose, double max_axis_tilt_rad) {
  if (auto top_down = toTopDownGrasp(grasp, pose, max_axis_tilt_rad)) return *top_down;
  const Eigen::Quaterniond q = pose.orientation.normalized();
  const Eigen::Vector3d axis_world = q * grasp.axis.normalized();
  const Eigen::Vector3d centre_world = pose.position_m + q * grasp.center_m;
  const double horizontal = std::hypot(axis_world.x(), axis_world.y());
  PlacedGrasp out;
  out.x_m = centre_world.x();
  out.y_m = centre_world.y();
  out.depth_m = centre_world.z();
  out.theta_rad = horizontal > 1e-12 ? wrapJawAngle(std::atan2(axis_world.y(), axis_world.x())) : 0.0;
  out.tilt_rad = std::atan2(std::abs(axis_world.z()), horizontal);
  out.closing_width_m = grasp.width_m;
  out.p_grasp = grasp.p_grasp;
  out.rotation = Eigen::AngleAxisd(out.theta_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return out;
}

struct SeedCodeChecker::Impl {
  std::vector<std::shared_ptr<ItemBvh>> item_models;                // per catalog item, item frame
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> slot_objects;  // current state, per slot
  std::vector<Eigen::Isometry3d> placements;                        // per slot
  std::vector<bool> at_origin;                                      // per slot
  std::array<GripperBox, 3> boxes;                                  // fully open: finger, finger, palm
  std::array<std::unique_ptr<fcl::CollisionObjectd>, 3> box_objects;
  fcl::CollisionRequestd request{1, false};
  fcl::CollisionResultd result;
};

namespace {

fcl::Transform3d toFcl(const Eigen::Isometry3d& pose) {
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.linear() = pose.linear();
  tf.translation() = pose.translation();
  return tf;
}

}  // namespace

SeedCodeChecker::SeedCodeChecker(const Catalog& catalog, const ParallelJawGripper& gripper,
                                 double fingertip_below_center_m)
    : impl_(std::make_unique<Impl>()), gripper_(gripper), fingertip_below_center_m_(fingertip_below_center_m) {
  gripper_.validate();
  if (!(fingertip_below_center_m >= 0.0) || !std::isfinite(fingertip_below_center_m)) {
    std::ostringstream message;
    message << "SeedCodeChecker: fingertip_below_center_m must be finite and >= 0, got " << fingertip_below_center_m;
    throw std::invalid_argument(message.str());
  }
  impl_->item_models.reserve(catalog.items.size());
  for (const ItemModel& item : catalog.items) impl_->item_models.push_back(buildItemBvh(item, "SeedCodeChecker"));
  impl_->boxes = gripper_.collisionBoxes(gripper_.max_opening_m);
  for (std::size_t b = 0; b < impl_->boxes.size(); ++b) {
    const Eigen::Vector3d& size = impl_->boxes[b].size_m;
    impl_->box_objects[b] =
        std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Boxd>(size.x(), size.y(), size.z()));
  }
}

SeedCodeChecker::~SeedCodeChecker() = default;

void SeedCodeChecker::setState(const PileState& state) {
  Impl& impl = *impl_;
  impl.slot_objects.clear();
  impl.placements.clear();
  impl.at_origin.assign(state.items.size(), false);
  for (std::size_t slot = 0; slot < state.items.size(); ++slot) {
    const ItemPose& pose = state.items[slot];
    if (pose.item_id < 0 || static_cast<std::size_t>(pose.item_id) >= impl.item_models.size()) {
      std::ostringstream message;
      message << "SeedCodeChecker::setState: items[" << slot << "].item_id " << pose.item_id
              << " outside the catalog [0, " << impl.item_models.size() << ")";
      throw std::invalid_argument(message.str());
    }
    const double qn = pose.orientation.norm();
    if (!pose.position_m.allFinite() || !pose.orientation.coeffs().allFinite() || !(qn > 0.5 && qn < 1.5)) {
      std::ostringstream message;
      message << "SeedCodeChecker::setState: items[" << slot << "] (id " << pose.item_id
              << ") has a bad pose: position " << pose.position_m.transpose() << ", quaternion (w x y z) "
              << pose.orientation.w() << " " << pose.orientation.vec().transpose();
      throw std::invalid_argument(message.str());
    }
    impl.placements.push_back(seedFakeItemPose(pose));
    auto object = std::make_unique<fcl::CollisionObjectd>(impl.item_models[static_cast<std::size_t>(pose.item_id)],
                                                          toFcl(impl.placements.back()));
    object->computeAABB();
    impl.slot_objects.push_back(std::move(object));
  }
}

Eigen::Isometry3d SeedCodeChecker::placement(std::size_t slot) const { return impl_->placements.at(slot); }
bool SeedCodeChecker::atOrigin(std::size_t slot) const { return impl_->at_origin.at(slot); }

SeedCodeCheckResult SeedCodeChecker::check(std::size_t target_slot, const Grasp& grasp) {
  Impl& impl = *impl_;
  if (target_slot >= impl.slot_objects.size()) {
    std::ostringstream message;
    message << "SeedCodeChecker::check: target slot " << target_slot << " outside the state's "
            << impl.slot_objects.size() << " items";
    throw std::invalid_argument(message.str());
  }
  ++grasp_checks_;
  if (!impl.at_origin[target_slot]) {
    impl.at_origin[target_slot] = true;
    impl.placements[target_slot] = Eigen::Isometry3d::Identity();
    impl.slot_objects[target_slot]->setTransform(fcl::Transform3d::Identity());
    impl.slot_objects[target_slot]->computeAABB();
  }
  for (int i = 0; i < kApproachPoses; ++i) {
    const Eigen::Isometry3d gripper = seedGripperInItem(grasp, i * kApproachStep_m, fingertip_below_center_m_);
    for (std::size_t b = 0; b < impl.boxes.size(); ++b) {
      fcl::Transform3d tf = toFcl(gripper);
      tf.translation() += gripper.linear() * impl.boxes[b].center_m;
      impl.box_objects[b]->setTransform(tf);
      impl.box_objects[b]->computeAABB();
    }
    for (std::size_t slot = 0; slot < impl.slot_objects.size(); ++slot) {
      fcl::CollisionObjectd* item = impl.slot_objects[slot].get();
      for (const auto& box : impl.box_objects) {
        if (!box->getAABB().overlap(item->getAABB())) continue;
        impl.result.clear();
        ++narrowphase_queries_;
        fcl::collide(box.get(), item, impl.request, impl.result);
        if (impl.result.isCollision()) return {false, static_cast<int>(slot), i};
      }
    }
  }
  return {};
}

}  // namespace deepbin
