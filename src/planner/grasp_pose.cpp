// Gripper poses (top-down and tilted) from item-frame grasps and item poses.
#include "planner/grasp_pose.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace deepbin {

double wrapJawAngle(double theta_rad) {
  if (!std::isfinite(theta_rad)) {
    std::ostringstream message;
    message << "wrapJawAngle: theta_rad is not finite (" << theta_rad << ")";
    throw std::invalid_argument(message.str());
  }
  // Bring into (-pi, pi], then fold by pi into (-pi/2, pi/2].
  double t = std::remainder(theta_rad, 2.0 * M_PI);  // [-pi, pi]
  if (t <= -M_PI_2) t += M_PI;
  if (t > M_PI_2) t -= M_PI;
  return t;
}

std::optional<PlacedGrasp> toTopDownGrasp(const Grasp& grasp, const ItemPose& pose, double max_tilt_rad) {
  const double axis_norm = grasp.axis.norm();
  if (!std::isfinite(axis_norm) || axis_norm < 1e-9 || !grasp.center_m.allFinite()) {
    std::ostringstream message;
    message << "toTopDownGrasp: grasp on item " << pose.item_id << " has an unusable axis ("
            << grasp.axis.transpose() << ") or centre (" << grasp.center_m.transpose() << ")";
    throw std::invalid_argument(message.str());
  }
  const Eigen::Quaterniond q = pose.orientation.normalized();
  const Eigen::Vector3d axis_world = q * (grasp.axis / axis_norm);
  const double horizontal = std::hypot(axis_world.x(), axis_world.y());
  const double tilt = std::atan2(std::abs(axis_world.z()), horizontal);
  if (tilt > max_tilt_rad) return std::nullopt;
  const Eigen::Vector3d centre_world = pose.position_m + q * grasp.center_m;
  PlacedGrasp out;
  out.x_m = centre_world.x();
  out.y_m = centre_world.y();
  out.depth_m = centre_world.z();
  out.theta_rad = wrapJawAngle(std::atan2(axis_world.y(), axis_world.x()));
  out.tilt_rad = tilt;
  out.closing_width_m = grasp.width_m * horizontal;
  out.p_grasp = grasp.p_grasp;
  out.rotation = Eigen::AngleAxisd(out.theta_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return out;
}

std::vector<PlacedGrasp> tiltedGrasps(const Grasp& grasp, const ItemPose& pose, double max_approach_tilt_rad,
                                      int tilt_levels, double top_down_max_axis_tilt_rad) {
  std::vector<PlacedGrasp> out;
  if (!(max_approach_tilt_rad > 0.0) || tilt_levels < 1) return out;
  const double axis_norm = grasp.axis.norm();
  if (!std::isfinite(axis_norm) || axis_norm < 1e-9 || !grasp.center_m.allFinite()) {
    std::ostringstream message;
    message << "tiltedGrasps: grasp on item " << pose.item_id << " has an unusable axis (" << grasp.axis.transpose()
            << ") or centre (" << grasp.center_m.transpose() << ")";
    throw std::invalid_argument(message.str());
  }
  const Eigen::Quaterniond q = pose.orientation.normalized();
  Eigen::Vector3d a = q * (grasp.axis / axis_norm);
  if (a.z() > 0.0) a = -a;  // the jaws are symmetric: let the axis point level or down
  const double elevation = std::asin(std::min(1.0, std::abs(a.z())));
  if (elevation > max_approach_tilt_rad) return out;
  // u: straight up made perpendicular to the axis; v completes the frame about the axis.
  Eigen::Vector3d u = Eigen::Vector3d::UnitZ() - a.z() * a;
  if (u.norm() < 1e-9) return out;  // vertical axis: no approach within the cone
  u.normalize();
  const Eigen::Vector3d v = a.cross(u);
  const Eigen::Vector3d centre = pose.position_m + q * grasp.center_m;

  auto place = [&](double phi) {
    const Eigen::Vector3d z = std::cos(phi) * u + std::sin(phi) * v;
    PlacedGrasp g;
    g.x_m = centre.x();
    g.y_m = centre.y();
    g.depth_m = centre.z();
    g.theta_rad = wrapJawAngle(std::atan2(a.y(), a.x()));
    g.tilt_rad = elevation;
    g.closing_width_m = grasp.width_m;
    g.p_grasp = grasp.p_grasp;
    g.rotation.col(0) = a;
    g.rotation.col(2) = z;
    g.rotation.col(1) = z.cross(a);
    g.approach_tilt_rad = std::acos(std::clamp(z.z(), -1.0, 1.0));
    out.push_back(g);
  };
  if (elevation > top_down_max_axis_tilt_rad) place(0.0);
  const double cos_e = std::cos(elevation);
  for (int k = 1; k <= tilt_levels; ++k) {
    const double t = max_approach_tilt_rad * k / tilt_levels;
    if (t <= elevation) continue;
    const double phi = std::acos(std::clamp(std::cos(t) / cos_e, -1.0, 1.0));
    place(phi);
    place(-phi);
  }
  return out;
}

GraspAction toGraspAction(const PlacedGrasp& grasp, int item_id) {
  GraspAction action;
  action.kind = GraspAction::Kind::Grasp;
  action.item_id = item_id;
  action.x_m = grasp.x_m;
  action.y_m = grasp.y_m;
  action.theta_rad = grasp.theta_rad;
  action.depth_m = grasp.depth_m;
  action.p_grasp = grasp.p_grasp;
  action.gripper_orientation = Eigen::Quaterniond(grasp.rotation).normalized();
  action.opening_m = grasp.closing_width_m;
  return action;
}

}  // namespace deepbin
