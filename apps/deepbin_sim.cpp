// deepbin_sim: serves one PileSim over LCM. Pipeline: reset -> PILE_STATE -> ACTION (this
// worker, current episode and step) -> step -> STEP_RESULT -> next PILE_STATE; stale,
// foreign or malformed actions are ignored or rejected, silence re-publishes the state.
// `--replay LOG` instead re-executes a recorded run and checks it bit for bit (no network).
// `--inject-explosion EPISODE:STEP` (tests only) makes the physics blow up before that step.
#include "transport/process_control.hpp"
#include "supervisor/child_channel.hpp"
#include "supervisor/exit_stats.hpp"
#include "catalog/catalog.hpp"
#include "config/run_catalog.hpp"
#include "transport/sim_log_replay.hpp"
#include "common/hashing.hpp"
#include "sim/pile_sim.hpp"
#include "transport/lcm_url.hpp"
#include "transport/messages.hpp"

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <fstream>
#include <iostream>
#include <csignal>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <utility>
#include <vector>

namespace {

using deepbin::splitmix64;

using Clock = std::chrono::steady_clock;
namespace tx = deepbin::transport;


using deepbin::transport::RateLimitedLog;

struct SimOptions {
  std::string lcm_url;
  bool allow_off_host = false;
  int worker_id = 0;
  std::uint64_t seed = 0;
  std::string catalog_dir;
  int items = 10;
  double action_timeout_s = 0.5;
  std::int64_t max_episodes = -1;  // < 0: unlimited
  std::int64_t first_episode = 0;  // id of the first episode (a restarted worker: a later one, e.g. from the time)
  std::string replay_log;          // non-empty: re-execute this log instead of serving
  std::string config_path;         // run config file (TOML); empty: every default
  std::string dump_config_path;    // non-empty: write the effective config here and exit
  // Fault injection (tests only): (episode id, step index) before whose action the physics is
  // made to explode; a step that does not simulate (a failed grasp) passes it to the next one.
  std::vector<std::pair<std::int64_t, int>> inject_explosions;
};

/// "EPISODE:STEP" (two non-negative integers) of --inject-explosion; throws naming the text.
std::pair<std::int64_t, int> parseEpisodeStep(const std::string& text) {
  const auto colon = text.find(':');
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no ':'");
    std::size_t used_episode = 0, used_step = 0;
    const long long episode = std::stoll(text.substr(0, colon), &used_episode);
    const int step = std::stoi(text.substr(colon + 1), &used_step);
    if (used_episode != colon || used_step != text.size() - colon - 1 || episode < 0 || step < 0) {
      throw std::invalid_argument("not two non-negative integers");
    }
    return {episode, step};
  } catch (const std::exception&) {
    throw std::invalid_argument("--inject-explosion '" + text + "': expected EPISODE:STEP (non-negative integers)");
  }
}

class SimServer {
 public:
  SimServer(lcm::LCM& lcm, deepbin::PileSim& sim, const SimOptions& options, std::uint64_t catalog_hash)
      : lcm_(lcm), sim_(sim), options_(options), catalog_hash_(catalog_hash),
        pile_seed_(splitmix64(options.seed ^ splitmix64(static_cast<std::uint64_t>(options.worker_id)))) {
    limits_.catalog_size = static_cast<int>(sim.catalog().items.size());
    lcm_.subscribe(tx::kActionChannel, &SimServer::onAction, this)->setQueueCapacity(tx::kSubscriptionQueueCapacity);
  }

  int run() {
    const auto run_started = Clock::now();
    startEpisode(options_.first_episode);
    const auto timeout = std::chrono::duration<double>(options_.action_timeout_s);
    while (!tx::stopRequested()) {
      lcm_.handleTimeout(50);  // short, so a stop signal is seen quickly
      const auto now = Clock::now();
      if (finished_) {
        // Keep answering re-sent final actions for a grace period, then exit.
        if (now - finished_at_ > 4 * timeout + std::chrono::seconds(1)) break;
        continue;
      }
      if (now - last_state_publish_ >= timeout) {
        ++state_republished_;
        publishState();
      }
    }
    spdlog::info("worker {}: stopping ({}); {} steps executed, {} episodes finished, {} state re-publishes, "
                 "{} duplicate actions answered", options_.worker_id, tx::stopRequested() ? "signal" : "max episodes",
                 steps_executed_, episodes_finished_, state_republished_, duplicates_answered_);
    for (const auto& [kind, n] : log_.counts()) spdlog::info("worker {}: {} x {}", options_.worker_id, n, kind);
    const double wall_s = std::chrono::duration<double>(Clock::now() - run_started).count();
    spdlog::info("worker {}: busy: busy_s={:.3f} wall_s={:.3f} busy_fraction={:.3f} cpu_s={:.3f} steps={} (step "
                 "{:.3f} s, reset {:.3f} s)", options_.worker_id, step_busy_s_ + reset_busy_s_, wall_s,
                 wall_s > 0 ? (step_busy_s_ + reset_busy_s_) / wall_s : 0.0,
                 static_cast<double>(std::clock()) / CLOCKS_PER_SEC, steps_executed_, step_busy_s_, reset_busy_s_);
    deepbin::supervisor::ExitStats stats{"deepbin_sim", wall_s, step_busy_s_ + reset_busy_s_,
                                         deepbin::supervisor::processCpuSeconds(),
                                         {{"step", step_busy_s_}, {"reset", reset_busy_s_}},
                                         {{"steps", steps_executed_}, {"episodes_finished", episodes_finished_},
                                          {"state_republishes", state_republished_},
                                          {"duplicate_actions_answered", duplicates_answered_}}};
    for (const auto& [kind, n] : log_.counts()) stats.counts[kind] = static_cast<std::int64_t>(n);
    deepbin::supervisor::writeExitStats(stats);  // (DEEPBIN_STATS_FILE: the launcher's benchmarks read it)
    return 0;
  }

 private:
  void startEpisode(std::int64_t episode_id) {
    const auto reset_started = Clock::now();
    sim_.reset(pile_seed_, episode_id);
    reset_busy_s_ += std::chrono::duration<double>(Clock::now() - reset_started).count();
    publishSimInfo(episode_id);
    const deepbin::ResetStats& stats = sim_.lastResetStats();
    int capped = 0;
    for (const auto& drop : stats.drops) capped += drop.hit_cap ? 1 : 0;
    if (capped > 0 || stats.items_lost > 0 || stats.exploded) {
      spdlog::warn("worker {} episode {}: reset with {} capped settles, {} items lost, exploded={}",
                   options_.worker_id, episode_id, capped, stats.items_lost, stats.exploded);
    }
    publishState();
  }

  void publishSimInfo(std::int64_t episode_id) {
    deepbin::sim_info_t info;
    info.utime = tx::nowUtime();
    info.worker_id = options_.worker_id;
    info.episode_id = episode_id;
    info.step_index = 0;
    info.base_seed = static_cast<std::int64_t>(options_.seed);
    info.pile_seed = static_cast<std::int64_t>(pile_seed_);
    info.items_per_episode = options_.items;
    info.catalog_hash = static_cast<std::int64_t>(catalog_hash_);
    info.catalog_dir = options_.catalog_dir;
    lcm_.publish(deepbin::replay::kSimInfoChannel, &info);
  }

  void publishState() {
    const deepbin::pile_state_t msg =
        tx::toMessage(sim_.state(), options_.worker_id, catalog_hash_, tx::nowUtime());
    lcm_.publish(tx::kPileStateChannel, &msg);
    last_state_publish_ = Clock::now();
  }

  void onAction(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    tx::Decoded<deepbin::grasp_action_t> decoded =
        tx::decodeMessage<deepbin::grasp_action_t>(*rbuf, limits_);
    if (!decoded) {
      log_.warn("malformed action rejected", decoded.error);
      return;
    }
    const deepbin::grasp_action_t& msg = *decoded.message;
    if (msg.worker_id != options_.worker_id) {
      log_.note("action for another worker ignored");
      return;
    }
    const deepbin::PileState& state = sim_.state();
    if (!finished_ && !sim_.done() && msg.episode_id == state.episode_id && msg.step_index == state.step_index) {
      execute(msg);
      return;
    }
    if (last_result_ && msg.episode_id == last_result_->episode_id && msg.step_index == last_result_->step_index) {
      // Re-sent action for the step just executed (its result was probably lost).
      ++duplicates_answered_;
      lcm_.publish(tx::kStepResultChannel, &*last_result_);
      if (!finished_) publishState();
      return;
    }
    log_.warn("stale action ignored", fmt::format("episode {} step {}, current episode {} step {}", msg.episode_id,
                                                  msg.step_index, state.episode_id, state.step_index));
  }

  /// True when --inject-explosion names this step (or a failed grasp carried it here).
  bool explosionDue(std::int64_t episode_id, int step_index) {
    const std::pair<std::int64_t, int> key{episode_id, step_index};
    if (explosion_carried_ == key) {
      explosion_carried_.reset();
      return true;
    }
    const auto& wanted = options_.inject_explosions;
    return std::find(wanted.begin(), wanted.end(), key) != wanted.end();
  }

  void execute(const deepbin::grasp_action_t& msg) {
    const deepbin::GraspAction action = tx::fromMessage(msg, limits_);
    const tx::MessageHeader header{0, options_.worker_id, msg.episode_id, msg.step_index};
    const bool inject = explosionDue(msg.episode_id, msg.step_index);
    if (inject) {
      // A real blow-up: far above the explosion speed, found by the physics' own check.
      sim_.injectVelocityForTesting(1000.0 * sim_.config().explosion_speed_m_s);
      spdlog::warn("worker {} episode {} step {}: fault injection: physics made to explode", options_.worker_id,
                   msg.episode_id, msg.step_index);
    }
    const auto started = Clock::now();
    deepbin::StepResult result;
    try {
      result = sim_.step(action);
    } catch (const deepbin::InvalidAction& e) {
      log_.warn("invalid action rejected", fmt::format("episode {} step {}: {}", msg.episode_id, msg.step_index, e.what()));
      return;
    }
    const double wall_s = std::chrono::duration<double>(Clock::now() - started).count();
    step_busy_s_ += wall_s;
    ++steps_executed_;
    tx::MessageHeader result_header = header;
    result_header.utime_us = tx::nowUtime();
    last_result_ = tx::toMessage(result, result_header, wall_s);
    lcm_.publish(tx::kStepResultChannel, &*last_result_);
    if (result.settle.hit_cap) {
      log_.warn("settle hit the cap", fmt::format("episode {} step {}", msg.episode_id, msg.step_index));
    }
    if (inject) {
      if (result.settle.exploded || result.done) {
        spdlog::warn("worker {} episode {} step {}: fault injection: episode ended ({})", options_.worker_id,
                     msg.episode_id, msg.step_index, deepbin::toString(result.termination));
      } else {
        explosion_carried_ = {msg.episode_id, msg.step_index + 1};  // nothing simulated (failed grasp): next step
      }
    }
    if (!result.done) {
      publishState();
      return;
    }
    ++episodes_finished_;
    spdlog::debug("worker {} episode {} done after {} steps: {}", options_.worker_id, msg.episode_id,
                  msg.step_index + 1, deepbin::toString(result.termination));
    if (options_.max_episodes >= 0 && episodes_finished_ >= options_.max_episodes) {
      finished_ = true;
      finished_at_ = Clock::now();
      return;
    }
    startEpisode(msg.episode_id + 1);
  }

  lcm::LCM& lcm_;
  deepbin::PileSim& sim_;
  SimOptions options_;
  std::uint64_t catalog_hash_;
  std::uint64_t pile_seed_;
  tx::ValidationLimits limits_;
  RateLimitedLog log_;
  std::optional<deepbin::step_result_t> last_result_;
  std::optional<std::pair<std::int64_t, int>> explosion_carried_;  // fault injection passed on by a failed grasp
  Clock::time_point last_state_publish_{};
  bool finished_ = false;
  Clock::time_point finished_at_{};
  double step_busy_s_ = 0.0, reset_busy_s_ = 0.0;  // wall time in PileSim::step / reset [s]
  std::int64_t steps_executed_ = 0, episodes_finished_ = 0, state_republished_ = 0, duplicates_answered_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  SimOptions options;
  CLI::App app{"deepbin_sim: serves one pile simulation over LCM"};
  app.add_option("--lcm-url", options.lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)");
  app.add_flag("--allow-off-host", options.allow_off_host, "accept a udpm URL with ttl != 0 (traffic may leave this host)");
  app.add_option("--worker-id", options.worker_id, "this simulator's worker id")->check(CLI::NonNegativeNumber);
  app.add_option("--seed", options.seed, "base seed; episode piles depend on (seed, worker id, episode id)");
  app.add_option("--catalog", options.catalog_dir, "folder of meshes to import (empty: built-in catalog)");
  app.add_option("--items", options.items, "items per episode")->check(CLI::Range(1, tx::kMaxItems));
  app.add_option("--action-timeout-s", options.action_timeout_s, "re-publish the state after this long without an action")
      ->check(CLI::PositiveNumber);
  app.add_option("--first-episode", options.first_episode, "id of the first episode (default 0); a restarted "
                 "worker may start at a later one (e.g. $(date +%s)) so its episode ids do not repeat")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-episodes", options.max_episodes, "stop after this many episodes (default: unlimited)");
  app.add_option("--replay", options.replay_log, "re-execute the actions of this run.lcmlog from its logged seeds and "
                 "check every pile state bit for bit (no network); --catalog overrides the logged catalog");
  app.add_option("--config", options.config_path, "run config file (TOML, see configs/default.toml; default: every "
                 "default); options given on the command line (--items) override it");
  app.add_option("--dump-config", options.dump_config_path, "write the effective config (file + command line) as "
                 "TOML to this file and exit");
  std::vector<std::string> inject_explosion_texts;
  app.add_option("--inject-explosion", inject_explosion_texts, "FOR TESTS (fault injection): EPISODE:STEP, make the "
                 "physics explode (every item thrown up at 1000x the explosion speed) just before that step, so the "
                 "real detection ends the episode with physics_failure; repeatable");
  CLI11_PARSE(app, argc, argv);
  try {
    for (const std::string& text : inject_explosion_texts) options.inject_explosions.push_back(parseEpisodeStep(text));
  } catch (const std::exception& e) {
    std::cerr << "deepbin_sim: " << e.what() << std::endl;
    return 2;
  }
  // A bad config file stops us before anything starts: its error (file:line:column) and exit code 2.
  deepbin::RunConfig run_config;
  try {
    run_config = deepbin::loadRunConfigOrDefaults(options.config_path);
    if (app.count("--items")) run_config.sim.items_per_episode = options.items;
    run_config.sim.validate();
  } catch (const std::exception& e) {
    std::cerr << "deepbin_sim: " << e.what() << std::endl;
    return 2;
  }
  options.items = run_config.sim.items_per_episode;
  if (!options.dump_config_path.empty()) {
    try {
      const std::string text = deepbin::dumpRunConfig(run_config);
      std::ofstream out(options.dump_config_path, std::ios::binary | std::ios::trunc);
      out << text;
      out.close();
      if (!out) throw std::runtime_error("cannot write '" + options.dump_config_path + "'");
    } catch (const std::exception& e) {
      std::cerr << "deepbin_sim --dump-config: " << e.what() << std::endl;
      return 1;
    }
    return 0;
  }
  if (!options.replay_log.empty()) {
    try {
      return deepbin::replay::replayLog(options.replay_log, app.count("--catalog") ? std::optional<std::string>(options.catalog_dir)
                                                                  : std::nullopt, run_config);
    } catch (const std::exception& e) {
      spdlog::error("deepbin_sim --replay: {}", e.what());
      return 1;
    }
  }

  tx::installStopSignalHandlers();
  try {
    const tx::ResolvedLcmUrl url = tx::resolveLcmUrl(options.lcm_url, options.allow_off_host);
    // The same catalog, config and fit filter as the planner, agent and renderer: item ids agree.
    deepbin::Catalog catalog = deepbin::loadRunCatalog(options.catalog_dir, run_config);
    const deepbin::SimConfig& config = run_config.sim;
    for (const auto& rejected : catalog.rejected) {
      spdlog::warn("catalog item '{}' left out: {}", rejected.name, rejected.reason);
    }
    std::size_t import_warnings = 0;
    for (const auto& item : catalog.items) import_warnings += item.warnings.size();
    if (import_warnings > 0) {
      spdlog::warn("catalog: {} import warnings (implausible URDF masses or inertias replaced); "
                   "deepbin_catalog_tool --catalog {} lists them",
                   import_warnings, options.catalog_dir);
    }
    deepbin::PileSim sim(catalog, config, run_config.gripper);
    lcm::LCM lcm(url.url);
    if (!lcm.good()) {
      spdlog::error("cannot open LCM at '{}' (from {})", url.url, url.source);
      return 1;
    }
    const std::uint64_t catalog_hash = catalog.hash();
    spdlog::info("worker {}: {} catalog items (hash {:016x}), {} per episode, LCM '{}' (from {})", options.worker_id,
                 catalog.items.size(), catalog_hash, options.items, url.url, url.source);
    SimServer server(lcm, sim, options, catalog_hash);
    deepbin::supervisor::announceReady();  // subscribed: a launcher may start what talks to us
    return server.run();
  } catch (const std::exception& e) {
    spdlog::error("deepbin_sim: {}", e.what());
    return 1;
  }
}
