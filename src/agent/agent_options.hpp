// What one deepbin_agent run is asked to do (its command line): policy, workers, timeouts,
// output folder and, for dqn --train, the training schedule.
#pragma once

#include "evaluation/episode_stats.hpp"
#include "learner/dqn_agent.hpp"

#include <cstdint>
#include <string>

namespace deepbin::agent {

struct AgentOptions {
  std::string lcm_url;
  bool allow_off_host = false;
  std::string policy = "lowest";
  int episodes = 10;
  int worker_id = 0;
  int workers = 0;                // > 0: serve every worker on the URL (N expected; eval splits episodes)
  double worker_timeout_s = 5.0;  // no message from a worker for this long: unhealthy
  double health_log_every_s = 10.0;
  double max_wall_s = 0.0;        // > 0: stop (and write the outputs) this long after the first state
  std::string out_dir;
  std::uint64_t seed = 0;
  double timeout_s = 1.0;        // re-send the action after this long without a result
  double first_state_timeout_s = 30.0;
  double first_candidates_timeout_s = 60.0;  // fail when the planner never answers
  double stall_timeout_s = 60.0;  // give up when nothing new arrives for this long
  double gamma = kDefaultGamma;
  std::string catalog_dir;        // dqn: the simulator's catalog (its size and hash)
  std::string checkpoint;         // dqn evaluation: the network to load
  // Training (dqn --train):
  bool train = false;
  std::string features = "simple";
  std::string model = "mlp";
  std::int64_t train_steps = 2000;  // environment steps (observed transitions) in total
  std::int64_t checkpoint_every = 1000;
  bool resume = false;
  std::int64_t epsilon_decay_steps = DqnConfig{}.epsilon_decay_steps;  // Table 1: 20 000
  std::int64_t lr_decay_steps = DqnConfig{}.lr_decay_steps;
  int replay_capacity = DqnConfig{}.replay_capacity;  // transitions held (new runs)
  int ensemble_size = DqnConfig{}.ensemble_size;      // networks acting on their mean q (new runs)
  int running_average_episodes = 250;  // the learning curve's window (Table 1)
  RobotTimeModel time_model;           // [metrics]: robot_time_s and picks_per_hour of the records
};

}  // namespace deepbin::agent
