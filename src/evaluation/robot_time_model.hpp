// Simulated robot time per action: a fixed duration per motion phase (sense/plan, approach,
// close, lift, place, return; push, retreat), so an evaluation reports picks per hour in
// robot time (as Dex-Net 4.0 reports mean picks per hour, MPPH) and not in simulator wall time.
#pragma once

#include "mdp/pile_types.hpp"

namespace deepbin {

/// Durations [s] of the phases of one action. The cycles they make (step_s):
///   successful grasp (or oracle removal):
///       sense_plan + approach + close + lift + place + return
///   failed grasp (nothing came out; the lift finds the jaws empty, the arm is back above the
///   bin, where the next approach starts, so no place and no return):
///       sense_plan + approach + close + lift
///   push:            sense_plan + approach + push + retreat
///   no candidate:    sense_plan (the look that found nothing; not an action)
/// Defaults: a pick-and-place cycle of 8 s (450 picks/h at 100% success, ~400 at a 90% grasp
/// success rate). Industrial bin picking quotes pick cycles of about 6-10 s; Dex-Net 4.0
/// (Mahler et al., Science Robotics 2019) reports over 300 MPPH on an ABB YuMi, perception and
/// planning included, which the sense_plan phase stands for. Approach 2 s (from above the bin
/// to the pre-grasp pose and down at a cautious speed), close 0.5 s (a parallel-jaw gripper's
/// stroke), lift 1 s (out of the bin, slowly so that the pile is not dragged), place 2 s (to
/// the drop-off and open), return 1.5 s (back above the bin); a push (Zeng et al. 2018: the
/// closed gripper moved 10 cm) of 1 s at ~0.1 m/s, then 1 s to retreat above the bin.
struct RobotTimeModel {
  double sense_plan_s = 1.0;  // image, candidates, decision; every step, no-candidate steps too
  double approach_s = 2.0;    // above the bin -> pre-grasp/pre-push pose -> down to it
  double close_s = 0.5;       // jaws closing on the item
  double lift_s = 1.0;        // up out of the bin (with or without the item)
  double place_s = 2.0;       // to the drop-off, open
  double return_s = 1.5;      // drop-off -> above the bin (after a removal only)
  double push_s = 1.0;        // the push motion itself
  double retreat_s = 1.0;     // after a push, back up above the bin

  /// Throws std::invalid_argument naming the first field that is not finite and >= 0.
  void validate() const;

  /// Robot time of one step [s], by its kind and whether it removed its target.
  double stepTime_s(const StepResult& result) const;
  /// The cycles above [s].
  double successfulGrasp_s() const { return sense_plan_s + approach_s + close_s + lift_s + place_s + return_s; }
  double failedGrasp_s() const { return sense_plan_s + approach_s + close_s + lift_s; }
  double pushCycle_s() const { return sense_plan_s + approach_s + push_s + retreat_s; }
};

/// 3600 * removed / robot_time_s; NaN when robot_time_s <= 0.
double picksPerHour(double removed, double robot_time_s);

}  // namespace deepbin
