// deepbin_agent: answers each new pile state of one simulator with a policy's action
// (oracles lowest/highest; random, greedy, greedy_highest over the planner's candidates),
// re-sends on silence, records per-episode statistics, and after N complete episodes
// writes DIR/summary.json and DIR/episodes.csv. Policy dqn: a trained checkpoint, greedy;
// with --train it learns instead (DqnAgent: ε-greedy, transitions with the next state's
// candidates, periodic atomic checkpoints, learning curve) for --steps environment steps.
// Pipeline per step: PILE_STATE (+ CANDIDATES with the same worker/episode/step when the
// policy needs them) -> choose -> ACTION -> STEP_RESULT -> record.
// This file: the command line and the LCM wiring; the logic is agent::AgentCoordinator.
#include "agent/agent_coordinator.hpp"
#include "agent/candidate_policies.hpp"
#include "catalog/catalog.hpp"
#include "config/run_catalog.hpp"
#include "learner/dqn_agent.hpp"
#include "transport/lcm_url.hpp"
#include "transport/messages.hpp"
#include "transport/process_control.hpp"
#include "supervisor/child_channel.hpp"
#include "supervisor/exit_stats.hpp"

#include <nlohmann/json.hpp>

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <malloc.h>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace {

namespace tx = deepbin::transport;
namespace agent = deepbin::agent;

std::vector<agent::PlannedCandidate> plannedCandidates(const std::vector<tx::PlannedGrasp>& grasps) {
  std::vector<agent::PlannedCandidate> candidates;
  candidates.reserve(grasps.size());
  for (const tx::PlannedGrasp& g : grasps) candidates.push_back({g.grasp, g.grasp_index});
  return candidates;
}

/// The coordinator wired to LCM: decoded messages in, actions out, and the wait loop.
class LcmAgent {
 public:
  /// `limits`: what a message must satisfy (the run's crate; the catalog's size when known).
  LcmAgent(lcm::LCM& lcm, const agent::AgentOptions& options, const std::string& lcm_url, tx::ValidationLimits limits,
           std::unique_ptr<agent::Policy> policy, deepbin::DqnAgent* trainer = nullptr,
           std::uint64_t expected_catalog_hash = 0)
      : lcm_(lcm),
        limits_(std::move(limits)),
        coordinator_(options, lcm_url, std::move(policy),
                     [this](int worker_id, const agent::PendingAction& action) { publishAction(worker_id, action); },
                     trainer, expected_catalog_hash) {
    // (Deep queues: a flood of junk must not push real messages out while we learn or save.)
    lcm_.subscribe(tx::kPileStateChannel, &LcmAgent::onPileState, this)->setQueueCapacity(tx::kSubscriptionQueueCapacity);
    lcm_.subscribe(tx::kStepResultChannel, &LcmAgent::onStepResult, this)->setQueueCapacity(tx::kSubscriptionQueueCapacity);
    if (coordinator_.needsCandidates()) {
      lcm_.subscribe(tx::kCandidatesChannel, &LcmAgent::onCandidates, this)->setQueueCapacity(tx::kSubscriptionQueueCapacity);
    }
    // One JSON line per recorded episode to a launcher's progress pipe (nothing without one).
    coordinator_.setProgressSink([](const agent::AgentCoordinator::Progress& p) {
      const nlohmann::json line = {{"episodes_done", p.episodes_done}, {"episodes_wanted", p.episodes_wanted},
                                   {"steps_done", p.steps_done},       {"steps_wanted", p.steps_wanted},
                                   {"running_return", std::isfinite(p.running_return) ? p.running_return : 0.0},
                                   {"elapsed_s", p.elapsed_s}};
      deepbin::supervisor::reportProgress(line.dump());
    });
  }

  /// 0 when N episodes (or the training steps) were recorded and written, else non-zero.
  int run() {
    coordinator_.start();
    while (!tx::stopRequested() && !coordinator_.finished()) {
      // Wait for one message, then take every queued one, so the states of several workers
      // are decided together (one forward pass).
      if (lcm_.handleTimeout(coordinator_.hasReadyDecisions() ? 0 : 20) > 0) {
        for (int i = 0; i < 256 && lcm_.handleTimeout(0) > 0; ++i) {
        }
      }
      if (const std::optional<int> failure = coordinator_.tick()) return *failure;
    }
    if (tx::stopRequested()) {
      spdlog::error("stopped by a signal after {} of {} episodes", coordinator_.recordedEpisodes(),
                    coordinator_.episodesWanted());
      return 5;
    }
    coordinator_.finish();
    // (Its busy time is in the summary; DEEPBIN_STATS_FILE: the launcher's benchmarks read its CPU time.)
    deepbin::supervisor::writeExitStats({"deepbin_agent", std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count(),
                                         std::nullopt, deepbin::supervisor::processCpuSeconds(), {}, {}});
    return 0;
  }

 private:
  void publishAction(int worker_id, const agent::PendingAction& action) {
    const tx::MessageHeader header{tx::nowUtime(), worker_id, action.key.first, action.key.second};
    const deepbin::grasp_action_t msg = tx::toMessage(action.action, header, action.grasp_index);
    lcm_.publish(tx::kActionChannel, &msg);
  }

  void onPileState(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    agent::BusyScope busy = coordinator_.measureBusy();
    tx::Decoded<deepbin::pile_state_t> d = tx::decodeMessage<deepbin::pile_state_t>(*rbuf, limits_);
    if (!d) {
      coordinator_.rejectMalformed("malformed pile state rejected: " + d.error);
      return;
    }
    coordinator_.onPileState(d.message->worker_id, static_cast<std::uint64_t>(d.message->catalog_hash),
                             tx::fromMessage(*d.message, limits_));
  }

  void onCandidates(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    agent::BusyScope busy = coordinator_.measureBusy();
    tx::Decoded<deepbin::grasp_candidates_t> d = tx::decodeMessage<deepbin::grasp_candidates_t>(*rbuf, limits_);
    if (!d) {
      coordinator_.rejectMalformed("malformed candidates rejected: " + d.error);
      return;
    }
    coordinator_.onCandidates(d.message->worker_id, {d.message->episode_id, d.message->step_index},
                              plannedCandidates(tx::fromMessage(*d.message, limits_)));
  }

  void onStepResult(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    agent::BusyScope busy = coordinator_.measureBusy();
    tx::Decoded<deepbin::step_result_t> d = tx::decodeMessage<deepbin::step_result_t>(*rbuf, limits_);
    if (!d) {
      coordinator_.rejectMalformed("malformed step result rejected: " + d.error);
      return;
    }
    coordinator_.onStepResult(d.message->worker_id, {d.message->episode_id, d.message->step_index},
                              tx::fromMessage(*d.message, limits_));
  }

  lcm::LCM& lcm_;
  tx::ValidationLimits limits_;
  agent::AgentCoordinator coordinator_;
  const std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
};

}  // namespace

/// "worker W" or "workers: any (N expected)", for the start-up log line.
std::string workersText(const deepbin::agent::AgentOptions& options) {
  return options.workers > 0 ? fmt::format("any ({} expected)", options.workers) : std::to_string(options.worker_id);
}

namespace {

/// The command line: the agent's options, the config file and which config-backed options were given.
struct AgentCommandLine {
  deepbin::agent::AgentOptions options;
  std::string config_path;
  // Given on the command line (they override [learner] of the config file).
  bool epsilon_decay_given = false, lr_decay_given = false, replay_capacity_given = false, ensemble_given = false;
};

/// The command line into `cmd`; an exit code when the process must stop (--help, bad input).
std::optional<int> parseCommandLine(int argc, char** argv, AgentCommandLine& cmd) {
  deepbin::agent::AgentOptions& options = cmd.options;
  CLI::App app{"deepbin_agent: runs a policy against a deepbin_sim (and deepbin_planner) over LCM and writes "
               "evaluation statistics"};
  app.add_option("--lcm-url", options.lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)");
  app.add_flag("--allow-off-host", options.allow_off_host, "accept a udpm URL with ttl != 0 (traffic may leave this host)");
  app.add_option("--policy", options.policy, "policy (random, greedy, greedy_highest need deepbin_planner)")
      ->check(CLI::IsMember(deepbin::agent::kPolicyNames));
  app.add_option("--episodes", options.episodes, "complete episodes to record")->check(CLI::PositiveNumber);
  app.add_option("--worker-id", options.worker_id, "the simulator to talk to (without --workers)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--workers", options.workers, "serve every simulator on the URL, N of them expected (worker ids "
                 "0..N-1; an evaluation records episodes/N of each); default 0: only --worker-id")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--worker-timeout-s", options.worker_timeout_s, "a worker silent for this long is unhealthy: its "
                 "unfinished episode is discarded (a simulator re-publishes its state every --action-timeout-s)")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-wall-s", options.max_wall_s, "stop this long after the first state and write the outputs "
                 "(benchmarks; default 0: no limit)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--health-log-every-s", options.health_log_every_s, "with --workers: log per-worker health this often")
      ->check(CLI::PositiveNumber);
  app.add_option("--out", options.out_dir, "output folder for summary.json and episodes.csv")->required();
  app.add_option("--seed", options.seed, "seed of the policy's own generator (random); recorded in the summary");
  app.add_option("--timeout-s", options.timeout_s, "re-send an action after this long without its result")
      ->check(CLI::PositiveNumber);
  app.add_option("--first-state-timeout-s", options.first_state_timeout_s, "fail when no state arrives within this")
      ->check(CLI::PositiveNumber);
  app.add_option("--first-candidates-timeout-s", options.first_candidates_timeout_s,
                 "fail when no candidates arrive within this after the first state (policies that need them)")
      ->check(CLI::PositiveNumber);
  app.add_option("--stall-timeout-s", options.stall_timeout_s, "fail when no step completes for this long")
      ->check(CLI::PositiveNumber);
  app.add_option("--catalog", options.catalog_dir, "dqn: the simulator's catalog folder (default: built-in)");
  app.add_option("--checkpoint", options.checkpoint, "dqn evaluation: checkpoint file of a trained network");
  app.add_flag("--train", options.train, "dqn: learn (epsilon-greedy) instead of evaluating; writes DIR/checkpoint.bin, "
               "DIR/replay.bin, DIR/curve.csv");
  app.add_option("--features", options.features, "training: feature set")->check(CLI::IsMember({"simple", "complete", "stack", "pile", "local"}));
  app.add_option("--model", options.model, "training: approximator")->check(CLI::IsMember({"mlp", "linear"}));
  app.add_option("--steps", options.train_steps, "training: environment steps in total (a resume counts the earlier ones)")
      ->check(CLI::PositiveNumber);
  app.add_option("--checkpoint-every", options.checkpoint_every, "training: steps between checkpoints")
      ->check(CLI::PositiveNumber);
  app.add_option("--replay-capacity", options.replay_capacity, "training: transitions the replay buffer holds "
                 "(default: [learner] replay_capacity, 100000; a resume keeps the checkpoint's; small for soak tests, so it fills early)")
      ->check(CLI::PositiveNumber);
  app.add_option("--epsilon-decay-steps", options.epsilon_decay_steps,
                 "training: steps over which epsilon goes 1 -> 0.1 (Table 1: 20000; shorter for short runs)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--lr-decay-steps", options.lr_decay_steps, "training: steps over which the learning rate decays")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--ensemble", options.ensemble_size,
                 "training: independent networks learning from the one replay, acting on their mean q "
                 "(default: [learner] ensemble_size, 1; a resume keeps the checkpoint's)")
      ->check(CLI::Range(1, 64));
  app.add_flag("--resume", options.resume, "training: continue from DIR/checkpoint.bin (and DIR/replay.bin)");
  app.add_option("--config", cmd.config_path, "the run's config file (TOML; default: every default): its catalog "
                 "options, gripper and crate (dqn: the catalog's size and hash), [sim] gamma and [learner] (DQN settings)");
  CLI11_PARSE(app, argc, argv);
  cmd.epsilon_decay_given = app.count("--epsilon-decay-steps") > 0;
  cmd.lr_decay_given = app.count("--lr-decay-steps") > 0;
  cmd.replay_capacity_given = app.count("--replay-capacity") > 0;
  cmd.ensemble_given = app.count("--ensemble") > 0;
  return std::nullopt;
}

/// The config file's settings into the options; the command-line options override [learner] when given.
void applyConfig(AgentCommandLine& cmd, const deepbin::RunConfig& run_config) {
  deepbin::agent::AgentOptions& options = cmd.options;
  options.gamma = run_config.sim.gamma;
  // [learner] of the config; the command-line options override it when given.
  if (!cmd.epsilon_decay_given) options.epsilon_decay_steps = run_config.learner.dqn.epsilon_decay_steps;
  if (!cmd.lr_decay_given) options.lr_decay_steps = run_config.learner.dqn.lr_decay_steps;
  if (!cmd.replay_capacity_given) options.replay_capacity = run_config.learner.dqn.replay_capacity;
  if (!cmd.ensemble_given) options.ensemble_size = run_config.learner.dqn.ensemble_size;
  options.running_average_episodes = run_config.learner.running_average_episodes;
  options.time_model = run_config.metrics;
}

/// --train --resume: the DQN agent of DIR/checkpoint.bin (and DIR/replay.bin), checked against the options.
std::unique_ptr<deepbin::DqnAgent> resumeDqnAgent(const AgentCommandLine& cmd, int catalog_size) {
  const deepbin::agent::AgentOptions& options = cmd.options;
  const std::filesystem::path out(options.out_dir);
  auto dqn = std::make_unique<deepbin::DqnAgent>(
      deepbin::DqnAgent::loadCheckpoint((out / "checkpoint.bin").string(), catalog_size));
  if (dqn->featureKind() != deepbin::parseFeatureKind(options.features) ||
      dqn->modelKind() != deepbin::parseModelKind(options.model)) {
    throw std::invalid_argument(fmt::format("--resume: {} holds features {} / model {}, not the requested {} / {}",
                                            (out / "checkpoint.bin").string(), deepbin::toString(dqn->featureKind()),
                                            deepbin::toString(dqn->modelKind()), options.features, options.model));
  }
  if (cmd.replay_capacity_given) {
    spdlog::warn("--replay-capacity is ignored with --resume: the checkpoint's replay capacity is kept");
  }
  if (cmd.ensemble_given && options.ensemble_size != dqn->ensembleSize()) {
    throw std::invalid_argument(fmt::format("--resume: {} holds an ensemble of {} networks, not the requested {}",
                                            (out / "checkpoint.bin").string(), dqn->ensembleSize(), options.ensemble_size));
  }
  if (std::filesystem::exists(out / "replay.bin")) dqn->loadReplay((out / "replay.bin").string());
  spdlog::info("resumed from {} at {} steps, {} updates, {} transitions in replay", (out / "checkpoint.bin").string(),
               dqn->steps(), dqn->updates(), dqn->replay().size());
  return dqn;
}

/// The DQN agent: resumed, new (--train) or a trained checkpoint's (evaluation).
std::unique_ptr<deepbin::DqnAgent> makeDqnAgent(const AgentCommandLine& cmd, const deepbin::RunConfig& run_config,
                                                int catalog_size) {
  const deepbin::agent::AgentOptions& options = cmd.options;
  const std::filesystem::path out(options.out_dir);
  if (options.train) {
    if (!options.checkpoint.empty()) throw std::invalid_argument("--train writes DIR/checkpoint.bin; use --resume, not --checkpoint");
    // A run folder that cannot be made fails now (the error names it), not at the first checkpoint.
    std::filesystem::create_directories(out);
    if (options.resume) return resumeDqnAgent(cmd, catalog_size);
    deepbin::DqnConfig config = run_config.learner.dqn;
    config.gamma = run_config.sim.gamma;
    config.epsilon_decay_steps = options.epsilon_decay_steps;
    config.lr_decay_steps = options.lr_decay_steps;
    config.replay_capacity = options.replay_capacity;
    config.ensemble_size = options.ensemble_size;
    // Every candidate the planner can propose is kept in replay (with pushes: up to 30 per state).
    config.max_candidates = std::max(config.max_candidates, run_config.planner.maxCandidates(config.max_items));
    return std::make_unique<deepbin::DqnAgent>(config, deepbin::parseFeatureKind(options.features),
                                               deepbin::parseModelKind(options.model), catalog_size, options.seed);
  }
  if (options.checkpoint.empty()) throw std::invalid_argument("--policy dqn needs --checkpoint FILE (or --train)");
  return std::make_unique<deepbin::DqnAgent>(deepbin::DqnAgent::loadCheckpoint(options.checkpoint, catalog_size));
}

/// Opens LCM, makes the policy and runs the agent until its episodes (or steps) are done: the exit code.
int serve(const AgentCommandLine& cmd, const deepbin::RunConfig& run_config) {
  const deepbin::agent::AgentOptions& options = cmd.options;
  const tx::ResolvedLcmUrl url = tx::resolveLcmUrl(options.lcm_url, options.allow_off_host);
  lcm::LCM lcm(url.url);
  if (!lcm.good()) {
    spdlog::error("cannot open LCM at '{}' (from {})", url.url, url.source);
    return 1;
  }
  if (options.policy != "dqn") {
    if (options.train || !options.checkpoint.empty()) throw std::invalid_argument("--train and --checkpoint are for --policy dqn");
    std::unique_ptr<deepbin::Policy> policy = deepbin::makeNonLearningPolicy(options.policy);
    spdlog::info("policy '{}', {} episodes, worker {}, seed {}, LCM '{}' (from {})", options.policy,
                 options.episodes, workersText(options), options.seed, url.url, url.source);
    LcmAgent agent(lcm, options, url.url, tx::limitsFor(-1, run_config.sim.crate), std::move(policy));
    return agent.run();
  }
  // The catalog the simulator uses (same config, import and fit filter), for its size and hash.
  const deepbin::Catalog catalog = deepbin::loadRunCatalog(options.catalog_dir, run_config);
  const int catalog_size = static_cast<int>(catalog.items.size());
  std::unique_ptr<deepbin::DqnAgent> dqn = makeDqnAgent(cmd, run_config, catalog_size);
  spdlog::info("policy dqn ({}; features {}, model {}, {} steps trained), worker {}, seed {}, LCM '{}' (from {})",
               options.train ? fmt::format("training to {} steps", options.train_steps) : "greedy evaluation",
               deepbin::toString(dqn->featureKind()), deepbin::toString(dqn->modelKind()), dqn->steps(),
               workersText(options), options.seed, url.url, url.source);
  LcmAgent agent(lcm, options, url.url, tx::limitsFor(catalog_size, run_config.sim.crate),
                 std::make_unique<deepbin::agent::DqnPolicy>(*dqn, options.train, options.seed),
                 options.train ? dqn.get() : nullptr, catalog.hash());
  return agent.run();
}

}  // namespace

int main(int argc, char** argv) {
  AgentCommandLine cmd;
  if (const std::optional<int> exit_code = parseCommandLine(argc, argv, cmd)) return *exit_code;
  // Large buffers (a checkpoint's replay image, several MB) from mmap, so their memory goes back
  // to the system after each save; glibc's dynamic threshold would otherwise keep them in the
  // heap and the resident size would jump by a replay image for minutes (seen in bench soak).
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
  // A bad config file stops us before anything starts: its error (file:line:column) and exit code 2.
  deepbin::RunConfig run_config;
  try {
    run_config = deepbin::loadRunConfigOrDefaults(cmd.config_path);
  } catch (const std::exception& e) {
    std::cerr << "deepbin_agent: " << e.what() << std::endl;
    return 2;
  }
  applyConfig(cmd, run_config);

  tx::installStopSignalHandlers();
  try {
    return serve(cmd, run_config);
  } catch (const std::exception& e) {
    spdlog::error("deepbin_agent: {}", e.what());
    return 1;
  }
}
