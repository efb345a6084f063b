// Robot time per step from the phase durations, and picks per hour.
#include "evaluation/robot_time_model.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace deepbin {

void RobotTimeModel::validate() const {
  const auto require = [](const char* field, double value) {
    if (!(std::isfinite(value) && value >= 0.0)) {
      throw std::invalid_argument(fmt::format("robot time model: {} = {} must be finite and >= 0", field, value));
    }
  };
  require("sense_plan_s", sense_plan_s);
  require("approach_s", approach_s);
  require("close_s", close_s);
  require("lift_s", lift_s);
  require("place_s", place_s);
  require("return_s", return_s);
  require("push_s", push_s);
  require("retreat_s", retreat_s);
}

double RobotTimeModel::stepTime_s(const StepResult& result) const {
  switch (result.action_kind) {
    case GraspAction::Kind::NoCandidate:
      return sense_plan_s;
    case GraspAction::Kind::Push:
      return pushCycle_s();
    case GraspAction::Kind::Grasp:
    case GraspAction::Kind::OracleRemove:
      return result.removed_ids.empty() ? failedGrasp_s() : successfulGrasp_s();
  }
  throw std::logic_error(fmt::format("robot time model: unknown action kind {}", static_cast<int>(result.action_kind)));
}

double picksPerHour(double removed, double robot_time_s) {
  return robot_time_s > 0.0 ? 3600.0 * removed / robot_time_s : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace deepbin
