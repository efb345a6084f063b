// One agent serving its workers: sessions, health, batched decisions, training, outputs.
#include "agent/agent_coordinator.hpp"

#include "agent/training_files.hpp"
#include "common/hashing.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <climits>
#include <ctime>
#include <fstream>
#include <iterator>
#include <limits>
#include <utility>

namespace deepbin::agent {

AgentCoordinator::AgentCoordinator(const AgentOptions& options, std::string lcm_url, std::unique_ptr<Policy> policy,
                                   ActionSender send, DqnAgent* trainer, std::uint64_t expected_catalog_hash,
                                   TimeSource now)
    : options_(options), lcm_url_(std::move(lcm_url)), policy_(std::move(policy)), send_(std::move(send)),
      trainer_(trainer), expected_catalog_hash_(expected_catalog_hash), now_(std::move(now)),
      curve_(options.running_average_episodes) {
  const std::filesystem::path dir(options_.out_dir);
  if (trainer_) {
    options_.episodes = INT_MAX;  // training runs by steps
    if (options_.resume) {
      reloadCurve(dir / "curve.csv", trainer_->steps(), curve_);
      worker_rows_written_ = worker_rows_total_ =
          countWorkerRows(dir / "curve_workers.csv", static_cast<std::size_t>(curve_.episodes()));
    }
    last_checkpoint_steps_ = trainer_->steps();
  }
  episodes_csv_ = std::make_unique<StreamedCsvFile>(dir / (trainer_ ? "train_episodes.csv" : "episodes.csv"),
                                                    episodesCsvHeader());
  episode_workers_csv_ = std::make_unique<StreamedCsvFile>(
      dir / (trainer_ ? "train_episode_workers.csv" : "episode_workers.csv"), workerEpisodesCsvHeader());
}

void AgentCoordinator::start() {
  started_ = now_();
  last_progress_ = started_;
  last_health_log_ = started_;
}

bool AgentCoordinator::finished() const {
  return totals_.episodes() >= options_.episodes ||
         (trainer_ && trainer_->steps() >= options_.train_steps) ||
         (options_.max_wall_s > 0 && catalog_known_ && now_() - first_state_at_ > seconds(options_.max_wall_s));
}

std::optional<int> AgentCoordinator::tick() {
  decideReady();
  if (!fatal_error_.empty()) {
    spdlog::error("{}", fatal_error_);
    return 7;
  }
  const auto now = now_();
  if (!seen_any_state_ && now - started_ > seconds(options_.first_state_timeout_s)) {
    spdlog::error("no pile state from {} on '{}' within {} s: is deepbin_sim running on this URL?", workerWords(),
                  lcm_url_, options_.first_state_timeout_s);
    return 3;
  }
  if (policy_->needsPlanner() && !seen_any_candidates_ && first_wait_ &&
      now - *first_wait_ > seconds(options_.first_candidates_timeout_s)) {
    spdlog::error("no grasp candidates for {} on '{}' within {} s of its first state: is deepbin_planner "
                  "running on this URL with the simulator's catalog?",
                  workerWords(), lcm_url_, options_.first_candidates_timeout_s);
    return 6;
  }
  if (seen_any_state_ && now - last_progress_ > seconds(options_.stall_timeout_s)) {
    spdlog::error("no progress for {} s ({}, {} of {} episodes done{})", options_.stall_timeout_s, workerWords(),
                  totals_.episodes(), options_.episodes, anyWaitingForCandidates() ? ", waiting for candidates" : "");
    return 4;
  }
  for (auto& [id, w] : workers_) {
    if (w.pending && now - w.pending_sent_at > seconds(options_.timeout_s)) {
      ++resends_;
      ++w.resends;
      sendPending(w);
    }
    if (w.healthy && now - w.last_seen > seconds(options_.worker_timeout_s)) markLost(w, now);
  }
  if (multiWorker() && now - last_health_log_ > seconds(options_.health_log_every_s)) {
    last_health_log_ = now;
    logHealth();
  }
  return std::nullopt;
}

void AgentCoordinator::finish() {
  const double wall_s = std::chrono::duration<double>(now_() - first_state_at_).count();
  if (trainer_) {
    BusyScope busy(busy_s_);
    saveTraining();
  }
  writeOutputs(wall_s, std::chrono::duration<double>(now_() - started_).count());
}

void AgentCoordinator::rejectMalformed(const std::string& what) {
  ++malformed_messages_;
  warnRateLimited(what);
}

std::string AgentCoordinator::workerWords() const {
  return multiWorker() ? fmt::format("any of the {} expected workers", options_.workers)
                       : fmt::format("worker {}", options_.worker_id);
}
bool AgentCoordinator::anyWaitingForCandidates() const {
  for (const auto& [id, w] : workers_) if (w.waiting_since) return true;
  return false;
}

/// Episodes of worker `id` that count towards --episodes: all of them with one worker;
/// with --workers N, worker w < N records its share (N episodes split as evenly as can be,
/// the smaller ids taking the remainder), so an evaluation's piles do not depend on which
/// worker happened to be faster. Training records every episode.
std::int64_t AgentCoordinator::quota(int id) const {
  if (trainer_) return std::numeric_limits<std::int64_t>::max();
  if (!multiWorker()) return id == options_.worker_id ? options_.episodes : 0;
  if (id >= options_.workers) return 0;
  const auto found = workers_.find(id);
  if (found != workers_.end() && found->second.quota_cap) return *found->second.quota_cap;
  const std::int64_t share = options_.episodes / options_.workers;
  return share + (id < options_.episodes % options_.workers ? 1 : 0);
}

/// The session of a message's worker, or null when this agent does not serve it.
WorkerSession* AgentCoordinator::session(int id) {
  if (!multiWorker() && id != options_.worker_id) return nullptr;  // another simulator's
  auto found = workers_.find(id);
  if (found == workers_.end()) {
    // Sessions are bounded: junk worker ids (a flood) must not grow memory without limit.
    const std::size_t max_sessions = std::max<std::size_t>(64, 4 * static_cast<std::size_t>(options_.workers));
    if (workers_.size() >= max_sessions) {
      warnRateLimited(fmt::format("worker {}: ignored, already {} workers known (at most {})", id, workers_.size(),
                                  max_sessions));
      return nullptr;
    }
    WorkerSession w;
    w.worker_id = id;
    w.first_seen = w.last_seen = now_();
    found = workers_.emplace(id, std::move(w)).first;
    if (multiWorker()) spdlog::info("worker {}: joined ({} workers known)", id, workers_.size());
  }
  WorkerSession& w = found->second;
  w.last_seen = now_();
  if (!w.healthy) {
    w.healthy = true;
    w.revived = true;
    spdlog::warn("worker {}: heard from again after being lost; rejoins", id);
  }
  return &w;
}

/// No message from `w` within --worker-timeout-s: unhealthy; its unfinished episode (and
/// its open transition) is discarded, the other workers go on.
void AgentCoordinator::markLost(WorkerSession& w, Clock::time_point now) {
  w.healthy = false;
  ++w.lost;
  const std::int64_t remaining = std::max<std::int64_t>(0, quota(w.worker_id) - w.recorded);
  if (!trainer_ && multiWorker() && remaining > 0) {
    // An evaluation must not wait for a dead worker: its remaining episodes go to the others.
    spare_quota_ += remaining;
    w.quota_cap = w.recorded;
    spdlog::warn("worker {}: its remaining {} episodes are recorded from the other workers (piles differ from an "
                 "undisturbed run)", w.worker_id, remaining);
  }
  const bool unfinished = w.episode && !w.episode_done;
  if (unfinished) ++w.discarded;
  spdlog::warn("worker {}: no message for {:.1f} s: unhealthy{}", w.worker_id,
               std::chrono::duration<double>(now - w.last_seen).count(),
               unfinished ? fmt::format("; its unfinished episode {} is discarded", w.episode->record(0).episode_id)
                          : std::string());
  // Only the statistics and the learning of that episode are dropped; the protocol state
  // (last action, pending re-sends) stays, so a worker that was only cut off for a while
  // carries on (its episode unrecorded) and a restarted one is recognized when it returns.
  w.episode.reset();
  w.episode_done = false;
  w.open.reset();
  w.expected_next = {-1, -1};
}

/// A worker that started over (a restarted simulator: its episode ids may repeat or jump).
void AgentCoordinator::restartSession(WorkerSession& w, const char* why) {
  ++w.restarts;
  if (w.episode && !w.episode_done) ++w.discarded;
  spdlog::warn("worker {}: restarted ({}); unfinished episode discarded, recording from its new episode",
               w.worker_id, why);
  w.episode.reset();
  w.episode_done = false;
  w.open.reset();
  w.pending.reset();
  w.latest_state.reset();
  w.candidates.clear();
  w.waiting_since.reset();
  w.last_acted.reset();
  w.stale_since.reset();
  w.unconfirmed_jump.reset();
  w.expected_next = {-1, -1};
}

bool AgentCoordinator::acceptCatalog(int worker_id, std::uint64_t catalog_hash, bool joinable) {
  if (!catalog_known_) {
    if (!joinable) return false;
    catalog_known_ = true;
    first_state_at_ = now_();
    catalog_hash_ = catalog_hash;
    if (expected_catalog_hash_ != 0 && catalog_hash_ != expected_catalog_hash_) {
      // (Not thrown: an exception must not cross the transport's dispatch, LCM's C code.) tick() stops on it.
      fatal_error_ = fmt::format("the simulator's catalog hash {:016x} is not that of --catalog ({:016x}): "
                                 "the network's item ids would not match",
                                 catalog_hash_, expected_catalog_hash_);
      return false;
    }
  }
  if (catalog_hash != catalog_hash_) {
    warnRateLimited(fmt::format("worker {}: pile state with catalog hash {:016x}, expected {:016x}: ignored",
                                worker_id, catalog_hash, catalog_hash_));
    return false;
  }
  return true;
}

bool AgentCoordinator::startRecording(WorkerSession& w, int worker_id, StepKey key, bool joinable) {
  if (w.recording) return true;
  if (!joinable) return false;
  w.recording = true;
  if (key.second == 0) {
    spdlog::info("worker {}: recording from episode {}", worker_id, key.first);
  } else {
    spdlog::warn("worker {}: joined in episode {} at step {} (no episode start within {} s); playing it out "
                 "unrecorded, recording from the next one", worker_id, key.first, key.second,
                 options_.worker_timeout_s);
  }
  return true;
}

/// After acting on (e, s), the simulator's next state is (e, s + 1) or, the episode over, the
/// next one's start (e + 1, 0). A state that skips ahead of that is taken when it comes again:
/// a simulator re-publishes its state until it gets an action (a restarted one, a later
/// --first-episode), while a corrupted or stray copy of a message comes once. (Acting on such
/// a copy sent the simulator an action for a step it never reached, and the live states that
/// followed looked older than it: the worker stalled.)
bool AgentCoordinator::confirmJump(WorkerSession& w, StepKey key) {
  const StepKey& acted = *w.last_acted;
  if (key == StepKey{acted.first, acted.second + 1} || key == StepKey{acted.first + 1, 0}) return true;
  if (w.unconfirmed_jump == key) {
    w.unconfirmed_jump.reset();
    return true;
  }
  w.unconfirmed_jump = key;
  ++jumps_held_;
  return false;
}

bool AgentCoordinator::checkEpisodeStart(WorkerSession& w, StepKey key, Clock::time_point now) {
  // Is this simulator starting over (killed and restarted, or back after being lost)?
  const bool older = key < *w.last_acted;
  const bool is_pending = w.pending && w.pending->key == key;
  if (w.revived && (key <= *w.last_acted || w.pending)) {
    // Back after being lost, at the start of an episode we cannot continue: start afresh.
    restartSession(w, fmt::format("back after being lost, at episode {}", key.first).c_str());
  } else if (older && !is_pending) {
    // The start of an episode older than what we acted on: a delayed copy, or a restarted
    // simulator counting from its first episode again. The latter keeps re-publishing it.
    if (!w.stale_since) w.stale_since = now;
    if (now - *w.stale_since < seconds(options_.worker_timeout_s)) return false;
    restartSession(w, fmt::format("its episode ids went back to {}", key.first).c_str());
  } else if (key > *w.last_acted && w.pending && now - w.pending_first_sent_at > seconds(options_.worker_timeout_s)) {
    // A new episode while our action for an older step has gone unanswered for long:
    // the simulator that should answer it is gone (restarted with a later --first-episode).
    restartSession(w, fmt::format("new episode {} while step ({}, {}) stays unanswered", key.first,
                                  w.pending->key.first, w.pending->key.second).c_str());
  } else if (key > *w.last_acted && !w.pending && w.episode && !w.episode_done) {
    // A new episode while ours is unfinished and nothing of ours is in flight.
    restartSession(w, fmt::format("new episode {} before episode {} ended", key.first, w.last_acted->first).c_str());
  }
  return true;
}

void AgentCoordinator::onPileState(int worker_id, std::uint64_t catalog_hash, PileState state) {
  WorkerSession* ws = session(worker_id);
  if (!ws) return;
  WorkerSession& w = *ws;
  const StepKey key{state.episode_id, state.step_index};
  seen_any_state_ = true;
  // Wait for the start of an episode; but a simulator that only re-publishes a mid-episode
  // state (its earlier agent was killed while it waited for an action) never starts one, so
  // after --worker-timeout-s that episode is played out, unrecorded (see decideReady).
  const bool joinable = key.second == 0 || now_() - w.first_seen > seconds(options_.worker_timeout_s);
  if (!acceptCatalog(worker_id, catalog_hash, joinable)) return;
  if (!startRecording(w, worker_id, key, joinable)) return;
  ++w.states;
  const auto now = now_();
  if (w.last_acted && key > *w.last_acted && !confirmJump(w, key)) return;
  if (w.last_acted && key >= *w.last_acted) w.stale_since.reset();  // the live simulator speaks
  if (key.second == 0 && w.last_acted && !checkEpisodeStart(w, key, now)) return;
  if (w.last_acted && key <= *w.last_acted) {
    // A re-published state: our action (or its result) was lost.
    // (Not right after sending: that copy may just have crossed our action.)
    if (w.pending && w.pending->key == key && now - w.pending_sent_at > seconds(0.1)) {
      ++resends_;
      ++w.resends;
      sendPending(w);
    }
    return;
  }
  if (w.latest_state && StepKey{w.latest_state->episode_id, w.latest_state->step_index} == key) {
    ++states_while_waiting_;  // re-published while we wait for its candidates
    return;
  }
  w.latest_state = std::move(state);
  if (policy_->needsPlanner() && !w.waiting_since) {
    w.waiting_since = now_();
    if (!first_wait_) first_wait_ = w.waiting_since;
  }
  if (w.pending) {
    // The simulator moved on but the result of our last step has not arrived: ask again
    // (the simulator re-publishes that result), act on this state after it.
    ++resends_;
    ++w.resends;
    sendPending(w);
    return;
  }
  queueIfReady(w);
}

void AgentCoordinator::onCandidates(int worker_id, StepKey key, std::vector<PlannedCandidate> candidates) {
  if (!multiWorker() && worker_id != options_.worker_id) return;
  const auto found = workers_.find(worker_id);
  if (found == workers_.end()) return;  // no state of that worker seen yet
  WorkerSession& w = found->second;
  if (w.last_acted && key <= *w.last_acted) return;  // for a state already answered
  seen_any_candidates_ = true;
  w.candidates[key] = std::move(candidates);
  // Every key kept is above the last one acted on, and the state to be decided next has the
  // lowest: drop the farthest ahead first, so that candidates for far-future steps (junk, or
  // forged) cannot push out the live one.
  while (w.candidates.size() > kCandidateSetsKept) w.candidates.erase(std::prev(w.candidates.end()));
  if (!w.pending) queueIfReady(w);
}

/// Puts `w` on the ready list when its latest state can be decided (candidates there).
void AgentCoordinator::queueIfReady(WorkerSession& w) {
  if (w.queued || !w.latest_state) return;
  const StepKey key{w.latest_state->episode_id, w.latest_state->step_index};
  if (w.last_acted && key <= *w.last_acted) {
    w.latest_state.reset();
    return;
  }
  if (policy_->needsPlanner() && w.candidates.find(key) == w.candidates.end()) return;
  w.queued = true;
  ready_.push_back(w.worker_id);
}

/// Decides for every ready worker at once (one forward pass for the dqn policy).
/// Pipeline: the ready decisions -> episode bookkeeping (and training's open transitions) ->
/// the policy's choices -> the actions sent.
void AgentCoordinator::decideReady() {
  if (ready_.empty()) return;
  BusyScope busy(busy_s_);
  std::vector<ReadyDecision> items = takeReadyDecisions();
  if (items.empty()) return;
  for (ReadyDecision& item : items) beginStep(item);
  chooseFor(items);
  for (ReadyDecision& item : items) act(item);
}

std::vector<AgentCoordinator::ReadyDecision> AgentCoordinator::takeReadyDecisions() {
  std::vector<ReadyDecision> items;
  items.reserve(ready_.size());
  for (const int id : ready_) {
    WorkerSession& w = workers_.at(id);
    w.queued = false;
    if (!w.latest_state || w.pending) continue;  // lost or moved on meanwhile
    const StepKey key{w.latest_state->episode_id, w.latest_state->step_index};
    if (w.last_acted && key <= *w.last_acted) {
      w.latest_state.reset();
      continue;
    }
    std::vector<PlannedCandidate> candidates;
    if (policy_->needsPlanner()) {
      const auto found = w.candidates.find(key);
      if (found == w.candidates.end()) continue;
      candidates = std::move(found->second);
      w.candidates.erase(w.candidates.begin(), std::next(found));
      w.waiting_since.reset();
    }
    ReadyDecision item;
    item.w = &w;
    item.state = std::move(*w.latest_state);
    item.planned = std::move(candidates);
    items.push_back(std::move(item));
    w.latest_state.reset();
  }
  ready_.clear();
  return items;
}

// Episode bookkeeping and the previous step's transition, before choosing.
void AgentCoordinator::beginStep(ReadyDecision& item) {
  WorkerSession& w = *item.w;
  const PileState& state = item.state;
  const StepKey key{state.episode_id, state.step_index};
  if (state.step_index == 0) {
    if (w.episode && !w.episode_done) {
      ++w.discarded;
      warnRateLimited(fmt::format("worker {}: episode {} ended without its final result; dropped from the "
                                  "statistics", w.worker_id, w.episode->record(0).episode_id));
    }
    w.episode.emplace(state.episode_id, options_.gamma, static_cast<int>(state.items.size()), options_.time_model);
    w.episode_done = false;
    w.episode_started_at = now_();
  } else if (!w.episode || w.episode_done || w.expected_next != key) {
    // Joined in the middle of an episode or missed a step: nothing to record for it.
    warnRateLimited(fmt::format("worker {}: state episode {} step {} is not the expected next step: not recorded",
                                w.worker_id, state.episode_id, state.step_index));
    w.episode.reset();
    w.open.reset();
  }
  if (trainer_) completeOpenTransition(w, state, item.planned);
}

// Each worker's episode has its own generator of policy draws, seeded as the in-process
// rollouts seed theirs from the worker's pile seed: the same candidates, the same draws.
void AgentCoordinator::chooseFor(std::vector<ReadyDecision>& items) {
  std::vector<PolicyDecision> decisions;
  decisions.reserve(items.size());
  for (ReadyDecision& item : items) {
    WorkerSession& w = *item.w;
    const PileState& state = item.state;
    if (state.step_index == 0 || w.policy_rng_episode != state.episode_id) {
      w.policy_rng = episodePolicyRng(workerPileSeed(options_.seed, w.worker_id), state.episode_id);
      w.policy_rng_episode = state.episode_id;
    }
    item.candidates = policyCandidates(*policy_, state, item.planned);
    decisions.push_back({&item.state, &item.candidates, &w.policy_rng});
  }
  std::vector<int> indices;
  std::vector<std::string> errors;
  policy_->chooseMany(decisions, indices, errors);
  for (std::size_t i = 0; i < items.size(); ++i) {
    items[i].index = indices[i];
    items[i].error = std::move(errors[i]);
  }
}

void AgentCoordinator::act(const ReadyDecision& item) {
  WorkerSession& w = *item.w;
  const PileState& state = item.state;
  const StepKey key{state.episode_id, state.step_index};
  if (!item.error.empty()) {
    // A planner answer that does not fit the state; the re-published state will bring a new one.
    warnRateLimited(fmt::format("worker {} episode {} step {}: policy could not choose: {}", w.worker_id,
                                state.episode_id, state.step_index, item.error));
    return;
  }
  const Choice choice = choiceOf(item.index, item.candidates, item.planned);
  if (choice.action.kind == GraspAction::Kind::NoCandidate) ++no_candidate_steps_;
  if (trainer_ && w.episode && (choice.action.kind == GraspAction::Kind::Grasp || choice.action.kind == GraspAction::Kind::Push)) {
    w.open.emplace();
    w.open->state = state;
    w.open->action = toActionFeatures(choice.action);
    w.open->key = key;
  }
  w.pending = PendingAction{key, choice.action, choice.grasp_index};
  w.pending_first_sent_at = now_();
  w.last_acted = key;
  sendPending(w);
}

void AgentCoordinator::sendPending(WorkerSession& w) {
  send_(w.worker_id, *w.pending);
  w.pending_sent_at = now_();
}

void AgentCoordinator::onStepResult(int worker_id, StepKey key, const StepResult& result) {
  if (!multiWorker() && worker_id != options_.worker_id) return;
  const auto found = workers_.find(worker_id);
  if (found == workers_.end()) return;
  WorkerSession& w = *session(worker_id);  // (a result is a sign of life too)
  if (!w.pending || w.pending->key != key) return;  // duplicate or not ours
  w.pending.reset();
  w.stale_since.reset();
  w.revived = false;
  last_progress_ = now_();
  ++steps_seen_;
  ++w.steps;
  if (result.action_kind != GraspAction::Kind::NoCandidate) {
    ++attempts_seen_;
    ++w.attempts;
  }
  if (trainer_ && w.open && w.open->key == key) {
    if (result.termination == Termination::PhysicsFailure) {
      // The simulator failed, not the action: its reward (items flung out) would teach a lie.
      // Not learned from; the episode ends (recorded with its termination) and the next starts.
      w.open.reset();
      ++physics_failure_transitions_dropped_;
      spdlog::warn("worker {} episode {} step {}: physics failure in the simulator; that transition is not "
                   "learned from", worker_id, key.first, key.second);
    } else {
      w.open->reward = result.reward;
      w.open->has_result = true;
      if (result.done) observe(w, false, PileState{}, {});  // terminal: the target is the reward alone
    }
  }
  if (w.episode && !w.episode_done) {
    w.episode->addStep(result);
    w.expected_next = StepKey{key.first, key.second + 1};
    if (result.done) {
      w.episode_done = true;
      ++w.episodes;
      const double wall_s = std::chrono::duration<double>(now_() - w.episode_started_at).count();
      const bool own_share = w.recorded < quota(w.worker_id);
      if ((own_share || (spare_quota_ > 0 && w.healthy)) && totals_.episodes() < options_.episodes) {
        if (!own_share) {
          --spare_quota_;
          if (w.quota_cap) ++*w.quota_cap;  // (a spare episode, not its own share)
        }
        recordEpisode(w, key, result, wall_s);
      }
    }
  }
  queueIfReady(w);
}

/// An episode of `w` that ended with `result` and counts: written to episodes.csv and the
/// worker file, added to the running summary (and, training, to the learning curve), reported.
void AgentCoordinator::recordEpisode(WorkerSession& w, StepKey key, const StepResult& result, double wall_s) {
  ++w.recorded;
  EpisodeRecord record = w.episode->record(wall_s);
  record.seed = options_.seed;  // (the run's seed and the worker: the keys of its pile, with the episode id)
  record.worker_id = w.worker_id;
  // Streamed to the files and the running summary, only the latest few kept in memory.
  episode_workers_csv_->append(
      workerEpisodeRow(static_cast<std::size_t>(totals_.episodes()), w.worker_id, record));
  episodes_csv_->append(episodesCsvRow(record));
  totals_.add(record);
  recent_records_.push_back(record);
  recent_workers_.push_back(w.worker_id);
  while (recent_records_.size() > kKeptRecords) {
    recent_records_.pop_front();
    recent_workers_.pop_front();
  }
  spdlog::info("worker {} episode {}: {} steps, return {:.3f}, {} ({} done)", w.worker_id, key.first,
               record.steps, record.discounted_return, toString(result.termination), totals_.episodes());
  recorded_steps_ += record.steps;
  Progress progress;
  progress.episodes_done = totals_.episodes();
  progress.elapsed_s = std::chrono::duration<double>(now_() - started_).count();
  if (trainer_) {
    pending_worker_rows_ += workerEpisodeRow(worker_rows_total_++, w.worker_id, record);
    const double average = curve_.addEpisode(trainer_->steps(), record.discounted_return,
                                             trainer_->epsilon(), trainer_->lastLoss());
    if (curve_.episodes() % 50 == 0) {
      spdlog::info("training: {} steps, {} updates, epsilon {:.3f}, loss {:.4f}, running average {:.3f}",
                   trainer_->steps(), trainer_->updates(), trainer_->epsilon(), trainer_->lastLoss(), average);
    }
    progress.steps_done = trainer_->steps();
    progress.steps_wanted = options_.train_steps;
    progress.running_return = average;
  } else {
    progress.episodes_wanted = options_.episodes;
    progress.steps_done = recorded_steps_;
    progress.running_return = totals_.summary(progress.elapsed_s).mean_return;
  }
  if (progress_sink_) progress_sink_(progress);
}

// The transition opened in the previous step of this worker's episode ends in `state`: its
// target bootstraps over `candidates`; none means no grasp is left and the episode ends there.
void AgentCoordinator::completeOpenTransition(WorkerSession& w, const PileState& state,
                            const std::vector<PlannedCandidate>& candidates) {
  if (!w.open || !w.open->has_result || w.open->key.first != state.episode_id ||
      w.open->key.second + 1 != state.step_index) {
    w.open.reset();
    return;
  }
  std::vector<GraspAction> next;
  next.reserve(candidates.size());
  for (const PlannedCandidate& c : candidates) next.push_back(c.grasp);
  // (has_next first: the by-value parameter may be moved into before other arguments are read)
  const bool has_next = !next.empty();
  observe(w, has_next, state, std::move(next));
}

void AgentCoordinator::observe(WorkerSession& w, bool has_next, const PileState& next_state,
             std::vector<GraspAction> next) {
  Transition t;
  t.state = std::move(w.open->state);
  t.action = w.open->action;
  t.reward = w.open->reward;
  t.done = !has_next;
  w.open.reset();
  try {  // (an exception must not cross the transport's dispatch, LCM's C code; tick() stops on fatal_error_)
    if (has_next) {
      t.next_state = next_state;
      // All of them (Q-learning's max), or the behaviour rule's choice ([learner] bootstrap).
      t.next_candidates = bootstrapCandidates(trainer_->config(), next_state, next);
    }
    trainer_->observe(t);
    if (!replay_full_logged_ && trainer_->replay().size() >= trainer_->replay().capacity()) {
      replay_full_logged_ = true;  // (from here on memory should stay flat: bench soak measures it)
      spdlog::info("replay buffer full: {} transitions at {} steps", trainer_->replay().capacity(), trainer_->steps());
    }
    if (trainer_->steps() - last_checkpoint_steps_ >= options_.checkpoint_every) saveTraining();
  } catch (const std::exception& e) {
    fatal_error_ = fmt::format("training step {}: {}", trainer_->steps(), e.what());
  }
}

/// Replay and curve first, then the checkpoint (the commit point: a resume trusts it and
/// reloads the curve up to its step), so a kill between the writes loses no curve rows.
void AgentCoordinator::saveTraining() {
  const std::filesystem::path dir(options_.out_dir);
  std::filesystem::create_directories(dir);
  const auto started = now_();
  trainer_->saveReplay((dir / "replay.bin").string());
  curve_.writeCsv(dir / "curve.csv");
  // Which worker each curve row came from; after a resume the kept rows of the earlier run come
  // first (copied from the file; rows there beyond them, of a save whose checkpoint never landed, cut).
  // (a failed write, e.g. a full disk, throws naming the file)
  rewriteCsvKeepingRows(dir / "curve_workers.csv", workerEpisodesCsvHeader(), worker_rows_written_,
                        pending_worker_rows_);
  worker_rows_written_ = worker_rows_total_;
  pending_worker_rows_.clear();
  trainer_->saveCheckpoint((dir / "checkpoint.bin").string());
  last_checkpoint_steps_ = trainer_->steps();
  const double write_s = std::chrono::duration<double>(now_() - started).count();
  checkpoint_write_s_.push_back(write_s);
  spdlog::info("checkpoint at {} steps ({} updates) in {:.3f} s (replay {} transitions): {}", trainer_->steps(),
               trainer_->updates(), write_s, trainer_->replay().size(), (dir / "checkpoint.bin").string());
}

nlohmann::json AgentCoordinator::healthJson() const {
  nlohmann::json workers = nlohmann::json::array();
  const auto now = now_();
  for (const auto& [id, w] : workers_) {
    workers.push_back({{"worker_id", id},
                       {"healthy", w.healthy},
                       {"states", w.states},
                       {"steps", w.steps},
                       {"grasp_attempts", w.attempts},
                       {"episodes", w.episodes},
                       {"recorded_episodes", w.recorded},
                       {"discarded_episodes", w.discarded},
                       {"lost", w.lost},
                       {"restarts", w.restarts},
                       {"resends", w.resends},
                       {"last_seen_s_ago", std::chrono::duration<double>(now - w.last_seen).count()},
                       // > 0: its state has waited this long for candidates (is its planner alive?)
                       {"waiting_for_candidates_s",
                        w.waiting_since ? std::chrono::duration<double>(now - *w.waiting_since).count() : 0.0}});
  }
  return workers;
}

void AgentCoordinator::logHealth() const {
  for (const auto& [id, w] : workers_) {
    spdlog::info("health worker {}: {}, {} states, {} steps, {} episodes ({} recorded, {} discarded), "
                 "{} lost, {} restarts, {} resends, last seen {:.2f} s ago{}",
                 id, w.healthy ? "healthy" : "UNHEALTHY", w.states, w.steps, w.episodes, w.recorded, w.discarded,
                 w.lost, w.restarts, w.resends, std::chrono::duration<double>(now_() - w.last_seen).count(),
                 w.waiting_since && now_() - *w.waiting_since > seconds(options_.worker_timeout_s)
                     ? fmt::format(", its state has waited {:.1f} s for candidates (is its planner running?)",
                                   std::chrono::duration<double>(now_() - *w.waiting_since).count())
                     : std::string());
  }
}

void AgentCoordinator::writeOutputs(double wall_s, double process_wall_s) {
  const std::filesystem::path dir(options_.out_dir);
  std::filesystem::create_directories(dir);
  EvaluationInfo info;
  info.policy = trainer_ ? options_.policy + "_training" : options_.policy;
  info.seed = options_.seed;
  info.lcm_url = lcm_url_;
  info.catalog_hash = catalog_hash_;
  info.worker_id = multiWorker() ? -1 : options_.worker_id;
  info.gamma = options_.gamma;
  info.time_model = options_.time_model;
  const EvaluationSummary summary = totals_.summary(wall_s);
  // A training run's episodes are not an evaluation: other names, so `compare` skips them.
  const std::filesystem::path summary_path = dir / (trainer_ ? "train_summary.json" : "summary.json");
  writeSummaryJson(summary_path, summary, info);
  episodes_csv_->commit();
  episode_workers_csv_->commit();
  // Per-worker health and the agent's busy time, added to the summary (atomically again).
  nlohmann::json j = nlohmann::json::parse(std::ifstream(summary_path));
  j["workers"] = healthJson();
  j["workers_expected"] = multiWorker() ? options_.workers : 1;
  j["steps_total"] = steps_seen_;        // every completed step, also of unfinished or unrecorded episodes
  j["malformed_messages"] = malformed_messages_;  // rejected by the decoder/validator, never acted on
  j["states_skipping_ahead_held"] = jumps_held_;  // taken only when re-published (confirmJump)
  nlohmann::json terminations = nlohmann::json::object();  // recorded episodes by how they ended
  for (const auto& [name, count] : totals_.terminations()) terminations[name] = count;
  j["terminations"] = terminations;
  j["physics_failure_transitions_dropped"] = physics_failure_transitions_dropped_;  // training: not learned from
  if (trainer_) {
    // What was trained, as the agent ran it: command-line overrides of [learner] (schedules,
    // ensemble, replay capacity) do not show in the run's config.toml.
    const DqnConfig& c = trainer_->config();
    j["learner"] = {{"features", toString(trainer_->featureKind())},
                    {"model", toString(trainer_->modelKind())},
                    {"ensemble_size", c.ensemble_size},
                    {"epsilon_decay_steps", c.epsilon_decay_steps},
                    {"lr_decay_steps", c.lr_decay_steps},
                    {"replay_capacity", c.replay_capacity},
                    {"prioritized_replay", c.prioritized_replay},
                    {"tied_slot_init", c.tied_slot_init}};
    // Wall time of each save (replay, curve, checkpoint) [s]; the last is the final save.
    j["checkpoint_write_s"] = checkpoint_write_s_;
    j["checkpoint_write_s_max"] = checkpoint_write_s_.empty()
                                      ? 0.0 : *std::max_element(checkpoint_write_s_.begin(), checkpoint_write_s_.end());
  }
  j["attempts_total"] = attempts_seen_;  // of those, grasp attempts (and oracle removals)
  j["attempts_per_s_total"] = wall_s > 0 ? static_cast<double>(attempts_seen_) / wall_s : 0.0;
  j["agent_busy_s"] = busy_s_;
  j["agent_wall_s"] = process_wall_s;
  j["agent_busy_fraction"] = process_wall_s > 0 ? busy_s_ / process_wall_s : 0.0;
  j["forward_passes"] = policy_->forwardPasses();
  j["batched_decisions"] = policy_->batchedDecisions();
  j["largest_batch"] = policy_->largestBatch();
  writeFileAtomically(summary_path, j.dump(2) + '\n');
  logHealth();
  spdlog::info("{} episodes of '{}': mean return {:.3f} +- {:.3f} (95%), {:.2f} episodes/s, {} resends, "
               "{} no-candidate steps, {} states re-published while waiting for candidates, {} states skipping ahead "
               "held until re-published; {} forward passes, "
               "{} decisions batched (largest batch {}); wrote {}",
               summary.episodes, options_.policy, summary.mean_return, summary.ci95,
               wall_s > 0 ? summary.episodes / wall_s : 0.0, resends_, no_candidate_steps_, states_while_waiting_,
               jumps_held_, policy_->forwardPasses(), policy_->batchedDecisions(), policy_->largestBatch(), summary_path.string());
  spdlog::info("busy: busy_s={:.3f} wall_s={:.3f} busy_fraction={:.3f} cpu_s={:.3f} steps={}", busy_s_,
               process_wall_s, process_wall_s > 0 ? busy_s_ / process_wall_s : 0.0,
               static_cast<double>(std::clock()) / CLOCKS_PER_SEC, steps_seen_);
}

void AgentCoordinator::warnRateLimited(const std::string& text) {
  const std::uint64_t n = ++warnings_;
  if (n <= 10 || (n & (n - 1)) == 0) spdlog::warn("(warning #{}) {}", n, text);
}

}  // namespace deepbin::agent
