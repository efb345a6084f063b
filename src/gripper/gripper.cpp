// Parallel-jaw gripper: validation, fit limits for the catalog, collision boxes.
#include "gripper/gripper.hpp"

#include <cmath>
#include <utility>
#include <sstream>
#include <stdexcept>

namespace deepbin {
namespace {

void requirePositive(double value, const char* field) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    std::ostringstream message;
    message << "ParallelJawGripper." << field << " must be positive and finite, got " << value;
    throw std::invalid_argument(message.str());
  }
}

}  // namespace

void ParallelJawGripper::validate() const {
  requirePositive(max_opening_m, "max_opening_m");
  requirePositive(finger_width_m, "finger_width_m");
  requirePositive(finger_length_m, "finger_length_m");
  requirePositive(finger_thickness_m, "finger_thickness_m");
  requirePositive(palm_width_m, "palm_width_m");
  requirePositive(palm_depth_m, "palm_depth_m");
  requirePositive(palm_height_m, "palm_height_m");
  for (const auto& [value, field] : {std::pair{wrist_diameter_m, "wrist_diameter_m"}, std::pair{wrist_length_m, "wrist_length_m"}}) {
    if (!(value >= 0.0) || !std::isfinite(value)) {
      std::ostringstream message;
      message << "ParallelJawGripper." << field << " must be finite and >= 0, got " << value;
      throw std::invalid_argument(message.str());
    }
  }
  if (wrist_length_m > 0.0 && !(wrist_diameter_m > 0.0)) {
    std::ostringstream message;
    message << "ParallelJawGripper.wrist_diameter_m must be positive when wrist_length_m (" << wrist_length_m
            << ") is, got " << wrist_diameter_m;
    throw std::invalid_argument(message.str());
  }
  const double needed = max_opening_m + 2.0 * finger_thickness_m;
  if (palm_width_m < needed) {
    std::ostringstream message;
    message << "ParallelJawGripper.palm_width_m " << palm_width_m
            << " is narrower than the fully open fingers (max_opening_m + 2 finger_thickness_m = " << needed << ")";
    throw std::invalid_argument(message.str());
  }
}

ItemFitLimits ParallelJawGripper::fitLimits(double crate_inner_size_m) const {
  validate();
  requirePositive(crate_inner_size_m, "fitLimits(crate_inner_size_m)");
  ItemFitLimits limits;
  limits.crate_inner_size_m = crate_inner_size_m;
  limits.gripper_max_opening_m = max_opening_m;
  return limits;
}

std::array<GripperBox, 3> ParallelJawGripper::collisionBoxes(double opening_m) const {
  validate();
  return collisionBoxesOfValid(opening_m);
}

std::array<GripperBox, 3> ParallelJawGripper::collisionBoxesOfValid(double opening_m) const {
  if (!(opening_m >= 0.0) || opening_m > max_opening_m) {
    std::ostringstream message;
    message << "ParallelJawGripper::collisionBoxes: opening_m " << opening_m << " outside [0, " << max_opening_m
            << "]";
    throw std::invalid_argument(message.str());
  }
  const Eigen::Vector3d finger_size(finger_thickness_m, finger_width_m, finger_length_m);
  const double finger_x = 0.5 * opening_m + 0.5 * finger_thickness_m;
  return {GripperBox{Eigen::Vector3d(-finger_x, 0.0, 0.5 * finger_length_m), finger_size},
          GripperBox{Eigen::Vector3d(finger_x, 0.0, 0.5 * finger_length_m), finger_size},
          GripperBox{Eigen::Vector3d(0.0, 0.0, finger_length_m + 0.5 * palm_height_m),
                     Eigen::Vector3d(palm_width_m, palm_depth_m, palm_height_m)}};
}

Eigen::Vector3d ParallelJawGripper::wristCenter() const {
  return Eigen::Vector3d(0.0, 0.0, finger_length_m + palm_height_m + 0.5 * wrist_length_m);
}

}  // namespace deepbin
