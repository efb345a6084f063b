// Parameters of the pile simulation: crate, drop, physics engine, equilibrium test,
// lift and the MDP (seed §3.1 with the reference implementation's numbers).
#pragma once

#include "mdp/crate.hpp"

#include <string>

namespace deepbin {

struct SimConfig {
  CrateConfig crate;
  // Reset.
  int items_per_episode = 10;
  double drop_height_m = 0.20;      // drop centre height above the crate floor
  double drop_jitter_m = 0.025;     // uniform +- in x, y and z
  double friction_min = 0.4;        // per-episode friction drawn uniformly from
  double friction_max = 0.6;        //   [min, max] for items without their own
  /// false: drop orientations uniform on SO(3). true: the seed's code (ScenePopulator): three
  /// Euler angles, each uniform in [0, 2 pi), through pybullet's getQuaternionFromEuler
  /// (eulerXyzQuaternion) - not uniform on SO(3).
  bool drop_euler_angles = false;
  // Physics engine (ODE quickstep).
  double step_s = 0.001;
  // 30 with our multi-point contact manifolds: measured (30 episodes, 10 items) against 50,
  // rest penetration 0.64 vs 1.2 mm built-in and 0.51 vs 0.51 mm random_objects, no settle cap,
  // no explosion, 32% (built-in) / 16% (random_objects) less CPU. libccd's single contacts
  // needed 50-100 (DESIGN.md).
  int solver_iterations = 30;
  double erp = 0.2;
  double cfm = 1e-5;
  double max_correcting_velocity_m_s = 0.3;
  double surface_layer_m = 0.0005;
  int max_contacts_per_pair = 6;
  double gravity_m_s2 = 9.81;
  double linear_damping = 0.0005;
  double angular_damping = 0.001;
  // Static equilibrium: every item moved less than these over `settle_interval_s`.
  double settle_interval_s = 0.02;
  double settle_position_tolerance_m = 0.004;
  double settle_angle_tolerance_rad = 3.14159265358979 / 32.0;
  /// 0: the angle test above. > 0: the seed's test (Scene.simulate_to_steady_state) instead:
  /// every component of the quaternion (x, y, z, w) changed by less than this (seed: pi/32,
  /// a rotation of about 0.2 to 0.34 rad).
  double settle_quaternion_component_tolerance = 0.0;
  double settle_min_s = 0.06;       // at least this long after a drop or removal
  double settle_cap_s = 3.0;        // stop settling here (reported as a capped settle)
  // Removal.
  double lift_speed_m_s = 0.5;      // constant upward velocity of the grasped item
  double lift_height_m = 0.26;      // lift until its centre of mass is this high, then take it
                                    // away; what rides on it above gone_z_max_m is gone too
  double stuck_penetration_m = 0.004; // deeper than this in a wall or the floor => stuck
  // Push: the closed gripper, a kinematic body, moved at this constant speed along the push.
  double push_speed_m_s = 0.1;
  /// The push stops (a force limit's stand-in) once a contact between items, or an item and
  /// the crate, is deeper than this: the gripper is pressing something into a wall or a jam.
  double push_stop_penetration_m = 0.003;
  // MDP.
  double gone_z_min_m = -0.10;      // items outside [gone_z_min, gone_z_max] are gone
  double gone_z_max_m = 0.25;
  double reward_removed = 1.0;
  double reward_fell_out = -10.0;
  int max_actions_without_removal = 10;  // failed grasps and pushes in a row, then the episode ends
  int max_steps = 100;
  double gamma = 0.9;
  // Safety.
  double explosion_speed_m_s = 20.0; // a body faster than this has exploded

  /// Throws std::invalid_argument naming the first out-of-range field.
  void validate() const;
};

}  // namespace deepbin
