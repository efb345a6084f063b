// What an in-process rollout needs (catalog, grasp database and the configs of the sim, the
// gripper and the planner): shared by EpisodeRunner and BinPickingSession.
#pragma once

#include "evaluation/robot_time_model.hpp"
#include "graspdb/grasp.hpp"
#include "gripper/gripper.hpp"
#include "planner/candidate_planner.hpp"
#include "sim/sim_config.hpp"

namespace deepbin {

/// Everything a rollout worker needs; shared read-only between threads.
struct RolloutSetup {
  const Catalog* catalog = nullptr;
  const GraspDatabase* database = nullptr;
  SimConfig sim;
  ParallelJawGripper gripper;
  PlannerConfig planner;
  SearchMode search = SearchMode::Heuristic;
  RobotTimeModel time_model;  // [metrics]: the records' robot_time_s
};

}  // namespace deepbin
