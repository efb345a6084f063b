// Validation of the simulation parameters: every field checked, the first bad one named.
#include "sim/sim_config.hpp"

#include "mdp/pile_types.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace deepbin {
namespace {

void require(bool ok, const char* field, double value, const char* rule) {
  if (ok && std::isfinite(value)) return;
  std::ostringstream msg;
  msg << "sim config: " << field << " = " << value << " is out of range (" << rule << ")";
  throw std::invalid_argument(msg.str());
}

}  // namespace

void SimConfig::validate() const {
  require(crate.inner_size_m >= 0.05 && crate.inner_size_m <= kMaxCrateInnerSize_m, "crate.inner_size_m",
          crate.inner_size_m, "0.05 .. 2");
  require(crate.wall_m > 0.0 && crate.wall_m <= kMaxCrateWall_m, "crate.wall_m", crate.wall_m, "0 < w <= 0.05");
  require(items_per_episode >= 1 && items_per_episode <= 64, "items_per_episode", items_per_episode, "1 .. 64");
  require(drop_height_m > 0.0 && drop_height_m < 2.0, "drop_height_m", drop_height_m, "0 .. 2");
  require(drop_jitter_m >= 0.0 && drop_jitter_m < crate.inner_size_m / 2, "drop_jitter_m", drop_jitter_m, "0 .. half the crate");
  require(friction_min > 0.0 && friction_min <= friction_max, "friction_min", friction_min, "0 < min <= max");
  require(friction_max <= 5.0, "friction_max", friction_max, "<= 5");
  require(step_s > 0.0 && step_s <= 0.01, "step_s", step_s, "0 < dt <= 0.01");
  require(solver_iterations >= 1 && solver_iterations <= 1000, "solver_iterations", solver_iterations, "1 .. 1000");
  require(erp > 0.0 && erp <= 1.0, "erp", erp, "0 < erp <= 1");
  require(cfm >= 0.0 && cfm < 1.0, "cfm", cfm, "0 <= cfm < 1");
  require(max_correcting_velocity_m_s > 0.0, "max_correcting_velocity_m_s", max_correcting_velocity_m_s, "> 0");
  require(surface_layer_m >= 0.0 && surface_layer_m < 0.01, "surface_layer_m", surface_layer_m, "0 .. 0.01");
  require(max_contacts_per_pair >= 1 && max_contacts_per_pair <= 32, "max_contacts_per_pair", max_contacts_per_pair, "1 .. 32");
  require(gravity_m_s2 >= 0.0 && gravity_m_s2 < 100.0, "gravity_m_s2", gravity_m_s2, "0 .. 100");
  require(linear_damping >= 0.0 && linear_damping < 1.0, "linear_damping", linear_damping, "0 .. 1");
  require(angular_damping >= 0.0 && angular_damping < 1.0, "angular_damping", angular_damping, "0 .. 1");
  require(settle_interval_s >= step_s, "settle_interval_s", settle_interval_s, ">= step_s");
  require(settle_position_tolerance_m > 0.0, "settle_position_tolerance_m", settle_position_tolerance_m, "> 0");
  require(settle_angle_tolerance_rad > 0.0, "settle_angle_tolerance_rad", settle_angle_tolerance_rad, "> 0");
  require(settle_quaternion_component_tolerance >= 0.0 && settle_quaternion_component_tolerance <= 2.0,
          "settle_quaternion_component_tolerance", settle_quaternion_component_tolerance, "0 (off) .. 2");
  require(settle_min_s >= 0.0, "settle_min_s", settle_min_s, ">= 0");
  require(settle_cap_s > settle_min_s && settle_cap_s <= 600.0, "settle_cap_s", settle_cap_s, "> settle_min_s, <= 600");
  require(lift_speed_m_s >= 0.001 && lift_speed_m_s <= 10.0, "lift_speed_m_s", lift_speed_m_s, "0.001 .. 10");
  require(lift_height_m > crate.inner_size_m && lift_height_m < 2.0, "lift_height_m", lift_height_m, "above the rim, < 2");
  require(stuck_penetration_m > 0.0, "stuck_penetration_m", stuck_penetration_m, "> 0");
  require(push_speed_m_s >= 0.001 && push_speed_m_s <= 2.0, "push_speed_m_s", push_speed_m_s, "in [0.001, 2]");
  require(push_stop_penetration_m > 0.0 && push_stop_penetration_m <= 0.05, "push_stop_penetration_m",
          push_stop_penetration_m, "in (0, 0.05]");
  require(gone_z_min_m < 0.0 && gone_z_max_m > crate.inner_size_m, "gone_z_min_m", gone_z_min_m, "min < 0 and max above the rim");
  // Nothing the simulator keeps (and publishes) may lie outside the crate's workspace.
  const Eigen::AlignedBox3d workspace = crateWorkspace(crate);
  require(gone_z_min_m >= workspace.min().z(), "gone_z_min_m", gone_z_min_m, "within the crate's workspace: >= -(inner + wall)");
  require(gone_z_max_m <= workspace.max().z(), "gone_z_max_m", gone_z_max_m, "within the crate's workspace: <= 4 inner sizes");
  require(max_actions_without_removal >= 1, "max_actions_without_removal", max_actions_without_removal, ">= 1");
  require(max_steps >= 1 && max_steps <= 1000000, "max_steps", max_steps, "1 .. 1000000");
  require(std::abs(reward_removed) <= kMaxRewardPerItem, "reward_removed", reward_removed, "|r| <= 1000");
  require(std::abs(reward_fell_out) <= kMaxRewardPerItem, "reward_fell_out", reward_fell_out, "|r| <= 1000");
  require(gamma > 0.0 && gamma <= 1.0, "gamma", gamma, "0 < gamma <= 1");
  require(explosion_speed_m_s > 1.0, "explosion_speed_m_s", explosion_speed_m_s, "> 1");
}

}  // namespace deepbin
