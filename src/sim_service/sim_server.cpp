// The simulator process's protocol without any transport (implementation): episode starts,
// the action checks (worker, episode, step, re-send, malformed), the step, fault injection
// and the re-publish timer.
#include "sim_service/sim_server.hpp"
#include "supervisor/exit_stats.hpp"

#include "common/hashing.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <ctime>

namespace deepbin::sim_service {

namespace tx = deepbin::transport;

const char* toString(ActionOutcome outcome) {
  switch (outcome) {
    case ActionOutcome::Executed: return "executed";
    case ActionOutcome::ResultResent: return "result re-sent";
    case ActionOutcome::Malformed: return "malformed";
    case ActionOutcome::ForeignWorker: return "another worker's";
    case ActionOutcome::Stale: return "stale";
    case ActionOutcome::Invalid: return "invalid";
  }
  return "?";
}

SimServer::SimServer(PileSim& sim, SimServerOptions options, std::uint64_t catalog_hash, SimOutbox& outbox,
                     TimeSource now)
    : sim_(sim), options_(std::move(options)), catalog_hash_(catalog_hash),
      pile_seed_(workerPileSeed(options_.seed, options_.worker_id)),
      outbox_(outbox), now_(std::move(now)) {
  limits_ = tx::limitsFor(static_cast<int>(sim.catalog().items.size()), sim.config().crate);
}

void SimServer::start() {
  started_ = now_();
  startEpisode(options_.first_episode);
}

bool SimServer::tick() {
  const double timeout_s = options_.action_timeout_s;
  if (finished_) {
    // Keep answering re-sent final actions for a grace period, then stop.
    return secondsSince(finished_at_) <= 4 * timeout_s + 1.0;
  }
  if (secondsSince(last_state_publish_) >= timeout_s) {
    ++counts_.state_republished;
    publishState();
  }
  return true;
}

void SimServer::logSummary(const char* why) const {
  const int worker = options_.worker_id;
  spdlog::info("worker {}: stopping ({}); {} steps executed, {} episodes finished, {} state re-publishes, "
               "{} duplicate actions answered", worker, why, counts_.steps_executed, counts_.episodes_finished,
               counts_.state_republished, counts_.duplicates_answered);
  for (const auto& [kind, n] : log_.counts()) spdlog::info("worker {}: {} x {}", worker, n, kind);
  const double wall_s = secondsSince(started_);
  const double busy_s = counts_.step_busy_s + counts_.reset_busy_s;
  spdlog::info("worker {}: busy: busy_s={:.3f} wall_s={:.3f} busy_fraction={:.3f} cpu_s={:.3f} steps={} (step "
               "{:.3f} s, reset {:.3f} s)", worker, busy_s, wall_s, wall_s > 0 ? busy_s / wall_s : 0.0,
               static_cast<double>(std::clock()) / CLOCKS_PER_SEC, counts_.steps_executed, counts_.step_busy_s,
               counts_.reset_busy_s);
  supervisor::ExitStats stats{"deepbin_sim", wall_s, busy_s, supervisor::processCpuSeconds(),
                              {{"step", counts_.step_busy_s}, {"reset", counts_.reset_busy_s}},
                              {{"steps", counts_.steps_executed}, {"episodes_finished", counts_.episodes_finished},
                               {"state_republishes", counts_.state_republished},
                               {"duplicate_actions_answered", counts_.duplicates_answered}}};
  for (const auto& [kind, n] : log_.counts()) stats.counts[kind] = static_cast<std::int64_t>(n);
  supervisor::writeExitStats(stats);  // (DEEPBIN_STATS_FILE: the launcher's benchmarks read it)
}

void SimServer::startEpisode(std::int64_t episode_id) {
  const auto reset_started = now_();
  sim_.reset(pile_seed_, episode_id);
  counts_.reset_busy_s += secondsSince(reset_started);
  publishSimInfo(episode_id);
  const ResetStats& stats = sim_.lastResetStats();
  int capped = 0;
  for (const auto& drop : stats.drops) capped += drop.hit_cap ? 1 : 0;
  if (capped > 0 || stats.items_lost > 0 || stats.exploded) {
    spdlog::warn("worker {} episode {}: reset with {} capped settles, {} items lost, exploded={}",
                 options_.worker_id, episode_id, capped, stats.items_lost, stats.exploded);
  }
  publishState();
}

void SimServer::publishSimInfo(std::int64_t episode_id) {
  deepbin::sim_info_t info;
  info.utime = tx::nowUtime();
  info.worker_id = options_.worker_id;
  info.episode_id = episode_id;
  info.step_index = 0;
  info.base_seed = static_cast<std::int64_t>(options_.seed);
  info.pile_seed = static_cast<std::int64_t>(pile_seed_);
  info.items_per_episode = sim_.config().items_per_episode;
  info.catalog_hash = static_cast<std::int64_t>(catalog_hash_);
  info.catalog_dir = options_.catalog_dir;
  tx::throwIfInvalid(info, limits_);  // (e.g. a --catalog path over 4 096 bytes: refused, not published)
  outbox_.publish(info);
}

void SimServer::publishState() {
  outbox_.publish(tx::toMessage(sim_.state(), options_.worker_id, catalog_hash_, tx::nowUtime()));
  last_state_publish_ = now_();
}

ActionVerdict SimServer::reject(ActionOutcome outcome, const std::string& kind, const std::string& text) {
  log_.warn(kind, text);
  return {outcome, text};
}

ActionVerdict SimServer::onAction(const void* data, std::size_t size) {
  const tx::Decoded<deepbin::grasp_action_t> decoded = tx::decodeMessage<deepbin::grasp_action_t>(data, size, limits_);
  if (!decoded) return reject(ActionOutcome::Malformed, "malformed action rejected", decoded.error);
  const deepbin::grasp_action_t& msg = *decoded.message;
  if (msg.worker_id != options_.worker_id) {
    log_.note("action for another worker ignored");
    return {ActionOutcome::ForeignWorker, fmt::format("for worker {}, this is worker {}", msg.worker_id,
                                                      options_.worker_id)};
  }
  const PileState& state = sim_.state();
  if (!finished_ && !sim_.done() && msg.episode_id == state.episode_id && msg.step_index == state.step_index) {
    return execute(msg);
  }
  if (last_result_ && msg.episode_id == last_result_->episode_id && msg.step_index == last_result_->step_index) {
    // Re-sent action for the step just executed (its result was probably lost).
    ++counts_.duplicates_answered;
    outbox_.publish(*last_result_);
    if (!finished_) publishState();
    return {ActionOutcome::ResultResent, ""};
  }
  return reject(ActionOutcome::Stale, "stale action ignored",
                fmt::format("episode {} step {}, current episode {} step {}", msg.episode_id, msg.step_index,
                            state.episode_id, state.step_index));
}

bool SimServer::explosionDue(const StepKey& key) {
  if (explosion_carried_ == key) {
    explosion_carried_.reset();
    return true;
  }
  const auto& wanted = options_.inject_explosions;
  return std::find(wanted.begin(), wanted.end(), key) != wanted.end();
}

void SimServer::injectExplosion(const deepbin::grasp_action_t& msg) {
  // A real blow-up: far above the explosion speed, found by the physics' own check.
  sim_.injectVelocityForTesting(1000.0 * sim_.config().explosion_speed_m_s);
  spdlog::warn("worker {} episode {} step {}: fault injection: physics made to explode", options_.worker_id,
               msg.episode_id, msg.step_index);
}

ActionVerdict SimServer::execute(const deepbin::grasp_action_t& msg) {
  const GraspAction action = tx::fromMessage(msg, limits_);
  const bool inject = explosionDue({msg.episode_id, msg.step_index});
  if (inject) injectExplosion(msg);
  const auto started = now_();
  StepResult result;
  try {
    result = sim_.step(action);
  } catch (const InvalidAction& e) {
    return reject(ActionOutcome::Invalid, "invalid action rejected",
                  fmt::format("episode {} step {}: {}", msg.episode_id, msg.step_index, e.what()));
  }
  const double wall_s = secondsSince(started);
  counts_.step_busy_s += wall_s;
  ++counts_.steps_executed;
  const tx::MessageHeader header{tx::nowUtime(), options_.worker_id, msg.episode_id, msg.step_index};
  last_result_ = tx::toMessage(result, header, wall_s);
  outbox_.publish(*last_result_);
  if (result.settle.hit_cap) {
    log_.warn("settle hit the cap", fmt::format("episode {} step {}", msg.episode_id, msg.step_index));
  }
  if (inject) {
    if (result.settle.exploded || result.done) {
      spdlog::warn("worker {} episode {} step {}: fault injection: episode ended ({})", options_.worker_id,
                   msg.episode_id, msg.step_index, deepbin::toString(result.termination));
    } else {
      explosion_carried_ = StepKey{msg.episode_id, msg.step_index + 1};  // nothing simulated (failed grasp): next step
    }
  }
  if (result.done) {
    finishEpisode(msg, result);
  } else {
    publishState();
  }
  return {ActionOutcome::Executed, ""};
}

void SimServer::finishEpisode(const deepbin::grasp_action_t& msg, const StepResult& result) {
  ++counts_.episodes_finished;
  spdlog::debug("worker {} episode {} done after {} steps: {}", options_.worker_id, msg.episode_id,
                msg.step_index + 1, deepbin::toString(result.termination));
  if (options_.max_episodes >= 0 && counts_.episodes_finished >= options_.max_episodes) {
    finished_ = true;
    finished_at_ = now_();
    return;
  }
  startEpisode(msg.episode_id + 1);
}

}  // namespace deepbin::sim_service
