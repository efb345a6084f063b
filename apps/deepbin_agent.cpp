// deepbin_agent: answers each new pile state of one simulator with a policy's action
// (oracles lowest/highest; random, greedy, greedy_highest over the planner's candidates),
// re-sends on silence, records per-episode statistics, and after N complete episodes
// writes DIR/summary.json and DIR/episodes.csv. Policy dqn: a trained checkpoint, greedy;
// with --train it learns instead (DqnAgent: ε-greedy, transitions with the next state's
// candidates, periodic atomic checkpoints, learning curve) for --steps environment steps.
// Pipeline per step: PILE_STATE (+ CANDIDATES with the same worker/episode/step when the
// policy needs them) -> choose -> ACTION -> STEP_RESULT -> record.
#include "transport/process_control.hpp"
#include "catalog/catalog.hpp"
#include "config/run_catalog.hpp"
#include "common/hashing.hpp"
#include "learner/baseline_policies.hpp"
#include "learner/dqn_agent.hpp"
#include "learner/episode_stats.hpp"
#include "learner/oracle_policies.hpp"
#include "learner/q_features.hpp"
#include "transport/lcm_url.hpp"
#include "transport/messages.hpp"

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <iostream>
#include <ctime>
#include <algorithm>
#include <climits>
#include <malloc.h>
#include <csignal>
#include <fstream>
#include <sstream>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <random>

namespace {

using Clock = std::chrono::steady_clock;
namespace tx = deepbin::transport;


const std::vector<std::string> kPolicyNames = {"lowest", "highest", "random", "greedy", "greedy_highest", "dqn"};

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
  double gamma = deepbin::kDefaultGamma;
  std::string catalog_dir;        // dqn: the simulator's catalog (its size and hash)
  std::string checkpoint;         // dqn evaluation: the network to load
  // Training (dqn --train):
  bool train = false;
  std::string features = "simple";
  std::string model = "mlp";
  std::int64_t train_steps = 2000;  // environment steps (observed transitions) in total
  std::int64_t checkpoint_every = 1000;
  bool resume = false;
  std::int64_t epsilon_decay_steps = deepbin::DqnConfig{}.epsilon_decay_steps;  // Table 1: 20 000
  std::int64_t lr_decay_steps = deepbin::DqnConfig{}.lr_decay_steps;
  int replay_capacity = deepbin::DqnConfig{}.replay_capacity;  // transitions held (new runs)
};

using StepKey = std::pair<std::int64_t, int>;  // (episode id, step index)

/// The decision of one step: the action and, for a planned grasp, its index in the item's
/// grasp list (sent along for the log).
struct Choice {
  deepbin::GraspAction action;
  int grasp_index = -1;
};

/// One pending decision: a worker's state and the candidates planned for it.
struct Decision {
  const deepbin::PileState* state = nullptr;
  const std::vector<tx::PlannedGrasp>* candidates = nullptr;
};

/// A policy as the agent process sees it.
class Policy {
 public:
  virtual ~Policy() = default;
  virtual bool needsCandidates() const = 0;
  virtual Choice choose(const deepbin::PileState& state, const std::vector<tx::PlannedGrasp>& candidates) = 0;
  /// Chooses for every decision (of different workers); errors[i] non-empty when decision i
  /// could not be made (its choice is then meaningless). Default: one choose() each.
  virtual void chooseMany(const std::vector<Decision>& decisions, std::vector<Choice>& choices,
                          std::vector<std::string>& errors) {
    choices.assign(decisions.size(), Choice{});
    errors.assign(decisions.size(), std::string());
    for (std::size_t i = 0; i < decisions.size(); ++i) {
      try {
        choices[i] = choose(*decisions[i].state, *decisions[i].candidates);
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
    }
  }
  std::uint64_t forwardPasses() const { return forward_passes_; }
  std::uint64_t batchedDecisions() const { return batched_decisions_; }
  std::size_t largestBatch() const { return largest_batch_; }

 protected:
  std::uint64_t forward_passes_ = 0;     // network evaluations (dqn)
  std::uint64_t batched_decisions_ = 0;  // decisions made in a forward pass shared with others
  std::size_t largest_batch_ = 0;        // most states in one forward pass
};

class OracleBoundPolicy : public Policy {
 public:
  explicit OracleBoundPolicy(deepbin::OraclePolicy policy) : policy_(policy) {}
  bool needsCandidates() const override { return false; }
  Choice choose(const deepbin::PileState& state, const std::vector<tx::PlannedGrasp>&) override {
    return {deepbin::chooseOracleAction(policy_, state), -1};
  }

 private:
  deepbin::OraclePolicy policy_;
};

class CandidateBaselinePolicy : public Policy {
 public:
  CandidateBaselinePolicy(deepbin::BaselinePolicy policy, std::uint64_t seed) : policy_(policy), rng_(seed) {}
  bool needsCandidates() const override { return true; }
  Choice choose(const deepbin::PileState& state, const std::vector<tx::PlannedGrasp>& candidates) override {
    std::vector<deepbin::GraspAction> actions;
    actions.reserve(candidates.size());
    for (const tx::PlannedGrasp& c : candidates) actions.push_back(c.grasp);
    const int index = deepbin::chooseBaselineCandidate(policy_, state, actions, rng_);
    if (index < 0) {
      Choice none;
      none.action.kind = deepbin::GraspAction::Kind::NoCandidate;
      return none;
    }
    return {candidates[static_cast<std::size_t>(index)].grasp, candidates[static_cast<std::size_t>(index)].grasp_index};
  }

 private:
  deepbin::BaselinePolicy policy_;
  std::mt19937_64 rng_;  // the only source of random draws of this policy
};

/// ε-greedy (training) or greedy (evaluation) over the online network's q. Several pending
/// states (of different workers) are scored in one forward pass over all their candidates.
class DqnPolicy : public Policy {
 public:
  DqnPolicy(deepbin::DqnAgent& agent, bool explore, std::uint64_t seed)
      : agent_(agent), explore_(explore),
        spec_{agent.featureKind(), agent.catalogSize(), agent.config().max_items}, builder_(spec_),
        rng_(deepbin::splitmix64(seed ^ 0x6261746368656421ULL)) {}
  bool needsCandidates() const override { return true; }
  Choice choose(const deepbin::PileState& state, const std::vector<tx::PlannedGrasp>& candidates) override {
    if (candidates.empty()) {
      Choice none;
      none.action.kind = deepbin::GraspAction::Kind::NoCandidate;
      return none;
    }
    std::vector<deepbin::ActionFeatures> features;
    features.reserve(candidates.size());
    for (const tx::PlannedGrasp& c : candidates) features.push_back(deepbin::toActionFeatures(c.grasp));
    ++forward_passes_;
    const std::size_t index = static_cast<std::size_t>(agent_.selectAction(state, features, explore_));
    return {candidates[index].grasp, candidates[index].grasp_index};
  }

  /// One decision: as choose() (DqnAgent::selectAction and its own ε draws, as with one
  /// worker). Several: ε draws from this policy's generator, then one forward pass of the
  /// online network over the candidates of every state that exploits.
  void chooseMany(const std::vector<Decision>& decisions, std::vector<Choice>& choices,
                  std::vector<std::string>& errors) override {
    if (decisions.size() <= 1) {
      Policy::chooseMany(decisions, choices, errors);
      return;
    }
    const std::size_t n = decisions.size();
    choices.assign(n, Choice{});
    errors.assign(n, std::string());
    batch_.clear(spec_.stateDim(), spec_.actionDim());
    std::vector<int> first_sample(n, -1);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double epsilon = agent_.epsilon();
    for (std::size_t i = 0; i < n; ++i) {
      const deepbin::PileState& state = *decisions[i].state;
      const std::vector<tx::PlannedGrasp>& candidates = *decisions[i].candidates;
      if (candidates.empty()) {
        choices[i].action.kind = deepbin::GraspAction::Kind::NoCandidate;
        continue;
      }
      if (explore_ && unit(rng_) < epsilon) {
        std::uniform_int_distribution<int> pick(0, static_cast<int>(candidates.size()) - 1);
        const tx::PlannedGrasp& c = candidates[static_cast<std::size_t>(pick(rng_))];
        choices[i] = {c.grasp, c.grasp_index};
        continue;
      }
      // Validate before appending, so a bad decision cannot leave a half-built block.
      if (static_cast<int>(state.items.size()) > spec_.max_items) {
        errors[i] = fmt::format("{} items, the network has {} item slots", state.items.size(), spec_.max_items);
        continue;
      }
      std::vector<double> target_z(candidates.size());
      try {
        for (std::size_t k = 0; k < candidates.size(); ++k) {
          target_z[k] = deepbin::FeatureBuilder::targetZ(state.items.data(), static_cast<int>(state.items.size()),
                                                         candidates[k].grasp.item_id);
        }
      } catch (const std::exception& e) {
        errors[i] = e.what();
        continue;
      }
      const int block = builder_.addState(batch_, state);
      first_sample[i] = batch_.samples();
      for (std::size_t k = 0; k < candidates.size(); ++k) {
        builder_.addSample(batch_, block, deepbin::toActionFeatures(candidates[k].grasp), target_z[k]);
      }
    }
    if (batch_.samples() == 0) return;
    agent_.online().forward(batch_, q_);
    ++forward_passes_;
    std::size_t states = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (first_sample[i] < 0) continue;
      ++states;
      const std::vector<tx::PlannedGrasp>& candidates = *decisions[i].candidates;
      std::size_t best = 0;
      for (std::size_t k = 1; k < candidates.size(); ++k) {
        if (q_(first_sample[i] + static_cast<int>(k)) > q_(first_sample[i] + static_cast<int>(best))) best = k;
      }
      choices[i] = {candidates[best].grasp, candidates[best].grasp_index};
    }
    if (states > 1) batched_decisions_ += states;
    largest_batch_ = std::max(largest_batch_, states);
  }

 private:
  deepbin::DqnAgent& agent_;
  bool explore_;
  deepbin::FeatureSpec spec_;
  deepbin::FeatureBuilder builder_;
  deepbin::FeatureBatch batch_;
  Eigen::VectorXf q_;
  std::mt19937_64 rng_;  // ε draws of batched decisions (one decision uses DqnAgent's own)
};

/// The catalog the simulator uses (same config, import and fit filter), for its size and hash.
deepbin::Catalog loadSimulatorCatalog(const std::string& dir, const deepbin::RunConfig& run_config) {
  return deepbin::loadRunCatalog(dir, run_config);
}

/// Episodes of an earlier run's curve.csv up to `max_step`, appended to `curve` (resume).
void reloadCurve(const std::filesystem::path& path, std::int64_t max_step, deepbin::LearningCurve& curve) {
  std::ifstream in(path);
  if (!in) return;
  std::string line;
  std::getline(in, line);  // header: episode,step,return,running_average,epsilon,loss
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
    if (cells.size() < 6) {
      throw std::runtime_error(fmt::format("'{}' line {}: {} cells, expected 6", path.string(), line_number, cells.size()));
    }
    const std::int64_t step = std::stoll(cells[1]);
    if (step > max_step) break;
    curve.addEpisode(step, std::stod(cells[2]), std::stod(cells[4]), std::stod(cells[5]));
  }
}

/// The first `rows` data lines of a curve_workers.csv (those of the curve rows a resume kept);
/// none when the file is missing (a run from before it existed). Throws for a malformed line.
std::vector<std::string> reloadWorkerRows(const std::filesystem::path& path, std::size_t rows) {
  std::vector<std::string> kept;
  std::ifstream in(path);
  if (!in) return kept;
  std::string line;
  std::getline(in, line);  // header: row,worker_id,episode_id,steps,return
  while (kept.size() < rows && std::getline(in, line)) {
    if (std::count(line.begin(), line.end(), ',') != 4 || line.rfind(std::to_string(kept.size()) + ",", 0) != 0) {
      throw std::runtime_error(fmt::format("'{}' line {}: expected row {} as row,worker_id,episode_id,steps,return, got '{}'",
                                           path.string(), kept.size() + 2, kept.size(), line));
    }
    kept.push_back(line);
  }
  return kept;
}

std::unique_ptr<Policy> makePolicy(const AgentOptions& options) {
  if (options.policy == "lowest" || options.policy == "highest") {
    return std::make_unique<OracleBoundPolicy>(deepbin::parseOraclePolicy(options.policy));
  }
  if (deepbin::isBaselinePolicyName(options.policy)) {
    // Offset the seed so the policy's draws are not the simulator's (which uses --seed too).
    return std::make_unique<CandidateBaselinePolicy>(deepbin::parseBaselinePolicy(options.policy),
                                                     options.seed ^ 0xa5e17b01c3d2f987ULL);
  }
  throw std::invalid_argument("--policy '" + options.policy + "' is not a known policy");
}

/// Adds the wall time of its scope to a busy-time counter [s].
class BusyScope {
 public:
  explicit BusyScope(double& busy_s) : busy_s_(busy_s), started_(Clock::now()) {}
  ~BusyScope() { busy_s_ += std::chrono::duration<double>(Clock::now() - started_).count(); }
  BusyScope(const BusyScope&) = delete;
  BusyScope& operator=(const BusyScope&) = delete;

 private:
  double& busy_s_;
  Clock::time_point started_;
};

/// A transition waiting for its next state (training).
struct OpenTransition {
  deepbin::PileState state;
  deepbin::ActionFeatures action;
  StepKey key{-1, -1};
  double reward = 0.0;
  bool has_result = false;
};

/// Everything the agent knows about one simulator (worker): its protocol position, its
/// episode in progress, its open transition and its health. Nothing here is shared between
/// workers, so their episodes never mix.
struct WorkerSession {
  int worker_id = 0;
  // Protocol.
  bool recording = false;
  std::optional<StepKey> last_acted;
  std::optional<deepbin::PileState> latest_state;
  std::map<StepKey, std::vector<tx::PlannedGrasp>> candidates;  // received, not yet used
  std::optional<Clock::time_point> waiting_since;  // waiting for the candidates of latest_state
  std::optional<std::pair<StepKey, deepbin::grasp_action_t>> pending;
  Clock::time_point pending_sent_at{}, pending_first_sent_at{}, episode_started_at{}, last_seen{}, first_seen{};
  std::optional<Clock::time_point> stale_since;  // step-0 states older than what we acted on keep coming
  bool queued = false;                            // in the agent's ready list
  // Episode and learning.
  std::optional<deepbin::EpisodeAccumulator> episode;
  bool episode_done = false;
  StepKey expected_next{-1, -1};
  std::optional<OpenTransition> open;
  // Health.
  bool healthy = true;
  bool revived = false;  // heard from again after being lost, no step completed since
  std::optional<std::int64_t> quota_cap;  // evaluation: episodes it may still record after being lost
  std::int64_t attempts = 0;  // steps that tried to remove an item (grasp or oracle removal)
  std::int64_t states = 0, steps = 0, episodes = 0, recorded = 0, discarded = 0, restarts = 0, lost = 0,
               resends = 0;
};

class Agent {
 public:
  /// `trainer` (may be null): the DqnAgent that learns from every transition (--train).
  Agent(lcm::LCM& lcm, const AgentOptions& options, std::string lcm_url, std::unique_ptr<Policy> policy,
        deepbin::DqnAgent* trainer = nullptr, std::uint64_t expected_catalog_hash = 0)
      : lcm_(lcm), options_(options), lcm_url_(std::move(lcm_url)), policy_(std::move(policy)), trainer_(trainer),
        expected_catalog_hash_(expected_catalog_hash) {
    if (trainer_) {
      options_.episodes = INT_MAX;  // training runs by steps
      const std::filesystem::path dir(options_.out_dir);
      if (options_.resume) {
        reloadCurve(dir / "curve.csv", trainer_->steps(), curve_);
        resumed_worker_rows_ = reloadWorkerRows(dir / "curve_workers.csv", curve_.rows().size());
      }
      last_checkpoint_steps_ = trainer_->steps();
    }
    // (Deep queues: a flood of junk must not push real messages out while we learn or save.)
    lcm_.subscribe(tx::kPileStateChannel, &Agent::onPileState, this)->setQueueCapacity(tx::kSubscriptionQueueCapacity);
    lcm_.subscribe(tx::kStepResultChannel, &Agent::onStepResult, this)->setQueueCapacity(tx::kSubscriptionQueueCapacity);
    if (policy_->needsCandidates()) {
      lcm_.subscribe(tx::kCandidatesChannel, &Agent::onCandidates, this)->setQueueCapacity(tx::kSubscriptionQueueCapacity);
    }
  }

  /// 0 when N episodes (or the training steps) were recorded and written, else non-zero.
  int run() {
    const auto started = Clock::now();
    last_progress_ = started;
    auto last_health_log = started;
    while (!tx::stopRequested() && static_cast<int>(records_.size()) < options_.episodes &&
           !(trainer_ && trainer_->steps() >= options_.train_steps) &&
           !(options_.max_wall_s > 0 && catalog_known_ && Clock::now() - first_state_at_ > seconds(options_.max_wall_s))) {
      // Wait for one message, then take every queued one, so the states of several workers
      // are decided together (one forward pass).
      if (lcm_.handleTimeout(ready_.empty() ? 20 : 0) > 0) {
        for (int i = 0; i < 256 && lcm_.handleTimeout(0) > 0; ++i) {
        }
      }
      decideReady();
      if (!fatal_error_.empty()) {
        spdlog::error("{}", fatal_error_);
        return 7;
      }
      const auto now = Clock::now();
      if (!seen_any_state_ && now - started > seconds(options_.first_state_timeout_s)) {
        spdlog::error("no pile state from {} on '{}' within {} s: is deepbin_sim running on this URL?", workerWords(),
                      lcm_url_, options_.first_state_timeout_s);
        return 3;
      }
      if (policy_->needsCandidates() && !seen_any_candidates_ && first_wait_ &&
          now - *first_wait_ > seconds(options_.first_candidates_timeout_s)) {
        spdlog::error("no grasp candidates for {} on '{}' within {} s of its first state: is deepbin_planner "
                      "running on this URL with the simulator's catalog?",
                      workerWords(), lcm_url_, options_.first_candidates_timeout_s);
        return 6;
      }
      if (seen_any_state_ && now - last_progress_ > seconds(options_.stall_timeout_s)) {
        spdlog::error("no progress for {} s ({}, {} of {} episodes done{})", options_.stall_timeout_s, workerWords(),
                      records_.size(), options_.episodes, anyWaitingForCandidates() ? ", waiting for candidates" : "");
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
      if (multiWorker() && now - last_health_log > seconds(options_.health_log_every_s)) {
        last_health_log = now;
        logHealth();
      }
    }
    if (tx::stopRequested()) {
      spdlog::error("stopped by a signal after {} of {} episodes", records_.size(), options_.episodes);
      return 5;
    }
    const double wall_s = std::chrono::duration<double>(Clock::now() - first_state_at_).count();
    if (trainer_) {
      BusyScope busy(busy_s_);
      saveTraining();
    }
    writeOutputs(wall_s, std::chrono::duration<double>(Clock::now() - started).count());
    return 0;
  }

 private:
  static std::chrono::duration<double> seconds(double s) { return std::chrono::duration<double>(s); }
  bool multiWorker() const { return options_.workers > 0; }
  std::string workerWords() const {
    return multiWorker() ? fmt::format("any of the {} expected workers", options_.workers)
                         : fmt::format("worker {}", options_.worker_id);
  }
  bool anyWaitingForCandidates() const {
    for (const auto& [id, w] : workers_) if (w.waiting_since) return true;
    return false;
  }

  /// Episodes of worker `id` that count towards --episodes: all of them with one worker;
  /// with --workers N, worker w < N records its share (N episodes split as evenly as can be,
  /// the smaller ids taking the remainder), so an evaluation's piles do not depend on which
  /// worker happened to be faster. Training records every episode.
  std::int64_t quota(int id) const {
    if (trainer_) return std::numeric_limits<std::int64_t>::max();
    if (!multiWorker()) return id == options_.worker_id ? options_.episodes : 0;
    if (id >= options_.workers) return 0;
    const auto found = workers_.find(id);
    if (found != workers_.end() && found->second.quota_cap) return *found->second.quota_cap;
    const std::int64_t share = options_.episodes / options_.workers;
    return share + (id < options_.episodes % options_.workers ? 1 : 0);
  }

  /// The session of a message's worker, or null when this agent does not serve it.
  WorkerSession* session(int id) {
    if (!multiWorker() && id != options_.worker_id) return nullptr;  // another simulator's
    auto found = workers_.find(id);
    if (found == workers_.end()) {
      WorkerSession w;
      w.worker_id = id;
      w.first_seen = w.last_seen = Clock::now();
      found = workers_.emplace(id, std::move(w)).first;
      if (multiWorker()) spdlog::info("worker {}: joined ({} workers known)", id, workers_.size());
    }
    WorkerSession& w = found->second;
    w.last_seen = Clock::now();
    if (!w.healthy) {
      w.healthy = true;
      w.revived = true;
      spdlog::warn("worker {}: heard from again after being lost; rejoins", id);
    }
    return &w;
  }

  /// No message from `w` within --worker-timeout-s: unhealthy; its unfinished episode (and
  /// its open transition) is discarded, the other workers go on.
  void markLost(WorkerSession& w, Clock::time_point now) {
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
  void restartSession(WorkerSession& w, const char* why) {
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
    w.expected_next = {-1, -1};
  }

  void onPileState(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    BusyScope busy(busy_s_);
    tx::Decoded<deepbin::pile_state_t> d = tx::decodeMessage<deepbin::pile_state_t>(*rbuf);
    if (!d) {
      ++malformed_messages_;
      warnRateLimited("malformed pile state rejected: " + d.error);
      return;
    }
    const deepbin::pile_state_t& msg = *d.message;
    WorkerSession* ws = session(msg.worker_id);
    if (!ws) return;
    WorkerSession& w = *ws;
    const StepKey key{msg.episode_id, msg.step_index};
    seen_any_state_ = true;
    // Wait for the start of an episode; but a simulator that only re-publishes a mid-episode
    // state (its earlier agent was killed while it waited for an action) never starts one, so
    // after --worker-timeout-s that episode is played out, unrecorded (see decideReady).
    const bool joinable = msg.step_index == 0 || Clock::now() - w.first_seen > seconds(options_.worker_timeout_s);
    if (!catalog_known_) {
      if (!joinable) return;
      catalog_known_ = true;
      first_state_at_ = Clock::now();
      catalog_hash_ = static_cast<std::uint64_t>(msg.catalog_hash);
      if (expected_catalog_hash_ != 0 && catalog_hash_ != expected_catalog_hash_) {
        // (Not thrown: an exception must not cross LCM's C dispatch.) run() stops on it.
        fatal_error_ = fmt::format("the simulator's catalog hash {:016x} is not that of --catalog ({:016x}): "
                                   "the network's item ids would not match",
                                   catalog_hash_, expected_catalog_hash_);
        return;
      }
    }
    if (static_cast<std::uint64_t>(msg.catalog_hash) != catalog_hash_) {
      warnRateLimited(fmt::format("worker {}: pile state with catalog hash {:016x}, expected {:016x}: ignored",
                                  msg.worker_id, static_cast<std::uint64_t>(msg.catalog_hash), catalog_hash_));
      return;
    }
    if (!w.recording) {
      if (!joinable) return;
      w.recording = true;
      if (msg.step_index == 0) {
        spdlog::info("worker {}: recording from episode {}", msg.worker_id, msg.episode_id);
      } else {
        spdlog::warn("worker {}: joined in episode {} at step {} (no episode start within {} s); playing it out "
                     "unrecorded, recording from the next one", msg.worker_id, msg.episode_id, msg.step_index,
                     options_.worker_timeout_s);
      }
    }
    ++w.states;
    const auto now = Clock::now();
    if (msg.step_index == 0 && w.last_acted) {
      // Is this simulator starting over (killed and restarted, or back after being lost)?
      const bool older = key < *w.last_acted;
      const bool is_pending = w.pending && w.pending->first == key;
      if (w.revived && (key <= *w.last_acted || w.pending)) {
        // Back after being lost, at the start of an episode we cannot continue: start afresh.
        restartSession(w, fmt::format("back after being lost, at episode {}", msg.episode_id).c_str());
      } else if (older && !is_pending) {
        // The start of an episode older than what we acted on: a delayed copy, or a restarted
        // simulator counting from its first episode again. The latter keeps re-publishing it.
        if (!w.stale_since) w.stale_since = now;
        if (now - *w.stale_since < seconds(options_.worker_timeout_s)) return;
        restartSession(w, fmt::format("its episode ids went back to {}", msg.episode_id).c_str());
      } else if (key > *w.last_acted && w.pending && now - w.pending_first_sent_at > seconds(options_.worker_timeout_s)) {
        // A new episode while our action for an older step has gone unanswered for long:
        // the simulator that should answer it is gone (restarted with a later --first-episode).
        restartSession(w, fmt::format("new episode {} while step ({}, {}) stays unanswered", msg.episode_id,
                                      w.pending->first.first, w.pending->first.second).c_str());
      } else if (key > *w.last_acted && !w.pending && w.episode && !w.episode_done) {
        // A new episode while ours is unfinished and nothing of ours is in flight.
        restartSession(w, fmt::format("new episode {} before episode {} ended", msg.episode_id, w.last_acted->first).c_str());
      }
    }
    if (w.last_acted && key <= *w.last_acted) {
      // A re-published state: our action (or its result) was lost.
      // (Not right after sending: that copy may just have crossed our action.)
      if (w.pending && w.pending->first == key && now - w.pending_sent_at > seconds(0.1)) {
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
    w.latest_state = tx::fromMessage(msg);
    if (policy_->needsCandidates() && !w.waiting_since) {
      w.waiting_since = Clock::now();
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

  void onCandidates(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    BusyScope busy(busy_s_);
    tx::Decoded<deepbin::grasp_candidates_t> d = tx::decodeMessage<deepbin::grasp_candidates_t>(*rbuf);
    if (!d) {
      ++malformed_messages_;
      warnRateLimited("malformed candidates rejected: " + d.error);
      return;
    }
    const deepbin::grasp_candidates_t& msg = *d.message;
    if (!multiWorker() && msg.worker_id != options_.worker_id) return;
    const auto found = workers_.find(msg.worker_id);
    if (found == workers_.end()) return;  // no state of that worker seen yet
    WorkerSession& w = found->second;
    const StepKey key{msg.episode_id, msg.step_index};
    if (w.last_acted && key <= *w.last_acted) return;  // for a state already answered
    seen_any_candidates_ = true;
    w.candidates[key] = tx::fromMessage(msg);
    while (w.candidates.size() > 8) w.candidates.erase(w.candidates.begin());  // oldest keys first
    if (!w.pending) queueIfReady(w);
  }

  /// Puts `w` on the ready list when its latest state can be decided (candidates there).
  void queueIfReady(WorkerSession& w) {
    if (w.queued || !w.latest_state) return;
    const StepKey key{w.latest_state->episode_id, w.latest_state->step_index};
    if (w.last_acted && key <= *w.last_acted) {
      w.latest_state.reset();
      return;
    }
    if (policy_->needsCandidates() && w.candidates.find(key) == w.candidates.end()) return;
    w.queued = true;
    ready_.push_back(w.worker_id);
  }

  /// Decides for every ready worker at once (one forward pass for the dqn policy).
  void decideReady() {
    if (ready_.empty()) return;
    BusyScope busy(busy_s_);
    struct Item {
      WorkerSession* w;
      deepbin::PileState state;
      std::vector<tx::PlannedGrasp> candidates;
    };
    std::vector<Item> items;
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
      std::vector<tx::PlannedGrasp> candidates;
      if (policy_->needsCandidates()) {
        const auto found = w.candidates.find(key);
        if (found == w.candidates.end()) continue;
        candidates = std::move(found->second);
        w.candidates.erase(w.candidates.begin(), std::next(found));
        w.waiting_since.reset();
      }
      items.push_back({&w, std::move(*w.latest_state), std::move(candidates)});
      w.latest_state.reset();
    }
    ready_.clear();
    if (items.empty()) return;
    // Episode bookkeeping and the previous step's transition, before choosing.
    for (Item& item : items) {
      WorkerSession& w = *item.w;
      const deepbin::PileState& state = item.state;
      const StepKey key{state.episode_id, state.step_index};
      if (state.step_index == 0) {
        if (w.episode && !w.episode_done) {
          ++w.discarded;
          warnRateLimited(fmt::format("worker {}: episode {} ended without its final result; dropped from the "
                                      "statistics", w.worker_id, w.episode->record(0).episode_id));
        }
        w.episode.emplace(state.episode_id, options_.gamma);
        w.episode_done = false;
        w.episode_started_at = Clock::now();
      } else if (!w.episode || w.episode_done || w.expected_next != key) {
        // Joined in the middle of an episode or missed a step: nothing to record for it.
        warnRateLimited(fmt::format("worker {}: state episode {} step {} is not the expected next step: not recorded",
                                    w.worker_id, state.episode_id, state.step_index));
        w.episode.reset();
        w.open.reset();
      }
      if (trainer_) completeOpenTransition(w, state, item.candidates);
    }
    std::vector<Decision> decisions;
    decisions.reserve(items.size());
    for (const Item& item : items) decisions.push_back({&item.state, &item.candidates});
    std::vector<Choice> choices;
    std::vector<std::string> errors;
    policy_->chooseMany(decisions, choices, errors);
    for (std::size_t i = 0; i < items.size(); ++i) {
      WorkerSession& w = *items[i].w;
      const deepbin::PileState& state = items[i].state;
      const StepKey key{state.episode_id, state.step_index};
      if (!errors[i].empty()) {
        // A planner answer that does not fit the state; the re-published state will bring a new one.
        warnRateLimited(fmt::format("worker {} episode {} step {}: policy could not choose: {}", w.worker_id,
                                    state.episode_id, state.step_index, errors[i]));
        continue;
      }
      const Choice& choice = choices[i];
      if (choice.action.kind == deepbin::GraspAction::Kind::NoCandidate) ++no_candidate_steps_;
      if (trainer_ && w.episode && choice.action.kind == deepbin::GraspAction::Kind::Grasp) {
        w.open.emplace();
        w.open->state = state;
        w.open->action = deepbin::toActionFeatures(choice.action);
        w.open->key = key;
      }
      const tx::MessageHeader header{tx::nowUtime(), w.worker_id, state.episode_id, state.step_index};
      w.pending = std::make_pair(key, tx::toMessage(choice.action, header, choice.grasp_index));
      w.pending_first_sent_at = Clock::now();
      w.last_acted = key;
      sendPending(w);
    }
  }

  void sendPending(WorkerSession& w) {
    w.pending->second.utime = tx::nowUtime();
    lcm_.publish(tx::kActionChannel, &w.pending->second);
    w.pending_sent_at = Clock::now();
  }

  void onStepResult(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    BusyScope busy(busy_s_);
    tx::Decoded<deepbin::step_result_t> d = tx::decodeMessage<deepbin::step_result_t>(*rbuf);
    if (!d) {
      ++malformed_messages_;
      warnRateLimited("malformed step result rejected: " + d.error);
      return;
    }
    const deepbin::step_result_t& msg = *d.message;
    if (!multiWorker() && msg.worker_id != options_.worker_id) return;
    const auto found = workers_.find(msg.worker_id);
    if (found == workers_.end()) return;
    WorkerSession& w = *session(msg.worker_id);  // (a result is a sign of life too)
    const StepKey key{msg.episode_id, msg.step_index};
    if (!w.pending || w.pending->first != key) return;  // duplicate or not ours
    w.pending.reset();
    w.stale_since.reset();
    w.revived = false;
    last_progress_ = Clock::now();
    const deepbin::StepResult result = tx::fromMessage(msg);
    ++steps_seen_;
    ++w.steps;
    if (result.action_kind != deepbin::GraspAction::Kind::NoCandidate) {
      ++attempts_seen_;
      ++w.attempts;
    }
    if (trainer_ && w.open && w.open->key == key) {
      if (result.termination == deepbin::Termination::PhysicsFailure) {
        // The simulator failed, not the action: its reward (items flung out) would teach a lie.
        // Not learned from; the episode ends (recorded with its termination) and the next starts.
        w.open.reset();
        ++physics_failure_transitions_dropped_;
        spdlog::warn("worker {} episode {} step {}: physics failure in the simulator; that transition is not "
                     "learned from", msg.worker_id, msg.episode_id, msg.step_index);
      } else {
        w.open->reward = result.reward;
        w.open->has_result = true;
        if (result.done) observe(w, false, deepbin::PileState{}, {});  // terminal: the target is the reward alone
      }
    }
    if (w.episode && !w.episode_done) {
      w.episode->addStep(result);
      w.expected_next = StepKey{msg.episode_id, msg.step_index + 1};
      if (result.done) {
        w.episode_done = true;
        ++w.episodes;
        const double wall_s = std::chrono::duration<double>(Clock::now() - w.episode_started_at).count();
        const bool own_share = w.recorded < quota(w.worker_id);
        if ((own_share || (spare_quota_ > 0 && w.healthy)) && static_cast<int>(records_.size()) < options_.episodes) {
          if (!own_share) {
            --spare_quota_;
            if (w.quota_cap) ++*w.quota_cap;  // (a spare episode, not its own share)
          }
          ++w.recorded;
          records_.push_back(w.episode->record(wall_s));
          record_workers_.push_back(w.worker_id);
          spdlog::info("worker {} episode {}: {} steps, return {:.3f}, {} ({} done)", w.worker_id, msg.episode_id,
                       records_.back().steps, records_.back().discounted_return, deepbin::toString(result.termination),
                       records_.size());
          if (trainer_) {
            const double average = curve_.addEpisode(trainer_->steps(), records_.back().discounted_return,
                                                     trainer_->epsilon(), trainer_->lastLoss());
            if (curve_.rows().size() % 50 == 0) {
              spdlog::info("training: {} steps, {} updates, epsilon {:.3f}, loss {:.4f}, running average {:.3f}",
                           trainer_->steps(), trainer_->updates(), trainer_->epsilon(), trainer_->lastLoss(), average);
            }
          }
        }
      }
    }
    queueIfReady(w);
  }

  // The transition opened in the previous step of this worker's episode ends in `state`: its
  // target bootstraps over `candidates`; none means no grasp is left and the episode ends there.
  void completeOpenTransition(WorkerSession& w, const deepbin::PileState& state,
                              const std::vector<tx::PlannedGrasp>& candidates) {
    if (!w.open || !w.open->has_result || w.open->key.first != state.episode_id ||
        w.open->key.second + 1 != state.step_index) {
      w.open.reset();
      return;
    }
    std::vector<deepbin::ActionFeatures> next;
    next.reserve(candidates.size());
    for (const tx::PlannedGrasp& c : candidates) next.push_back(deepbin::toActionFeatures(c.grasp));
    observe(w, !next.empty(), state, std::move(next));
  }

  void observe(WorkerSession& w, bool has_next, const deepbin::PileState& next_state,
               std::vector<deepbin::ActionFeatures> next) {
    deepbin::Transition t;
    t.state = std::move(w.open->state);
    t.action = w.open->action;
    t.reward = w.open->reward;
    t.done = !has_next;
    if (has_next) {
      t.next_state = next_state;
      t.next_candidates = std::move(next);
    }
    w.open.reset();
    try {  // (an exception must not cross LCM's C dispatch; run() stops on fatal_error_)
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
  void saveTraining() {
    const std::filesystem::path dir(options_.out_dir);
    std::filesystem::create_directories(dir);
    const auto started = Clock::now();
    trainer_->saveReplay((dir / "replay.bin").string());
    curve_.writeCsv(dir / "curve.csv");
    writeWorkerEpisodesCsv(dir / "curve_workers.csv", /*with_resumed_rows=*/true);
    trainer_->saveCheckpoint((dir / "checkpoint.bin").string());
    last_checkpoint_steps_ = trainer_->steps();
    const double write_s = std::chrono::duration<double>(Clock::now() - started).count();
    checkpoint_write_s_.push_back(write_s);
    spdlog::info("checkpoint at {} steps ({} updates) in {:.3f} s (replay {} transitions): {}", trainer_->steps(),
                 trainer_->updates(), write_s, trainer_->replay().size(), (dir / "checkpoint.bin").string());
  }

  /// Which worker each recorded episode (row of episodes.csv / curve.csv) came from; after a
  /// resume the rows of the earlier run (up to the checkpoint) come first.
  void writeWorkerEpisodesCsv(const std::filesystem::path& path, bool with_resumed_rows) const {
    std::string csv = "row,worker_id,episode_id,steps,return\n";
    const std::size_t first_row = with_resumed_rows ? resumed_worker_rows_.size() : 0;
    if (with_resumed_rows) {
      for (const std::string& row : resumed_worker_rows_) csv += row + '\n';
    }
    for (std::size_t i = 0; i < records_.size(); ++i) {
      csv += fmt::format("{},{},{},{},{:.17g}\n", first_row + i, record_workers_[i], records_[i].episode_id,
                         records_[i].steps, records_[i].discounted_return);
    }
    deepbin::writeFileAtomically(path, csv);  // (a failed write, e.g. a full disk, throws naming the file)
  }

  nlohmann::json healthJson() const {
    nlohmann::json workers = nlohmann::json::array();
    const auto now = Clock::now();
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

  void logHealth() const {
    for (const auto& [id, w] : workers_) {
      spdlog::info("health worker {}: {}, {} states, {} steps, {} episodes ({} recorded, {} discarded), "
                   "{} lost, {} restarts, {} resends, last seen {:.2f} s ago{}",
                   id, w.healthy ? "healthy" : "UNHEALTHY", w.states, w.steps, w.episodes, w.recorded, w.discarded,
                   w.lost, w.restarts, w.resends, std::chrono::duration<double>(Clock::now() - w.last_seen).count(),
                   w.waiting_since && Clock::now() - *w.waiting_since > seconds(options_.worker_timeout_s)
                       ? fmt::format(", its state has waited {:.1f} s for candidates (is its planner running?)",
                                     std::chrono::duration<double>(Clock::now() - *w.waiting_since).count())
                       : std::string());
    }
  }

  void writeOutputs(double wall_s, double process_wall_s) {
    const std::filesystem::path dir(options_.out_dir);
    std::filesystem::create_directories(dir);
    deepbin::EvaluationInfo info;
    info.policy = trainer_ ? options_.policy + "_training" : options_.policy;
    info.seed = options_.seed;
    info.lcm_url = lcm_url_;
    info.catalog_hash = catalog_hash_;
    info.worker_id = multiWorker() ? -1 : options_.worker_id;
    info.gamma = options_.gamma;
    const deepbin::EvaluationSummary summary = deepbin::summarize(records_, wall_s);
    // A training run's episodes are not an evaluation: other names, so `compare` skips them.
    const std::filesystem::path summary_path = dir / (trainer_ ? "train_summary.json" : "summary.json");
    deepbin::writeSummaryJson(summary_path, summary, info);
    deepbin::writeEpisodesCsv(dir / (trainer_ ? "train_episodes.csv" : "episodes.csv"), records_);
    writeWorkerEpisodesCsv(dir / (trainer_ ? "train_episode_workers.csv" : "episode_workers.csv"), false);
    // Per-worker health and the agent's busy time, added to the summary (atomically again).
    nlohmann::json j = nlohmann::json::parse(std::ifstream(summary_path));
    j["workers"] = healthJson();
    j["workers_expected"] = multiWorker() ? options_.workers : 1;
    j["steps_total"] = steps_seen_;        // every completed step, also of unfinished or unrecorded episodes
    j["malformed_messages"] = malformed_messages_;  // rejected by the decoder/validator, never acted on
    nlohmann::json terminations = nlohmann::json::object();  // recorded episodes by how they ended
    for (const deepbin::EpisodeRecord& r : records_) {
      const std::string name = deepbin::toString(r.termination);
      terminations[name] = terminations.value(name, 0) + 1;
    }
    j["terminations"] = terminations;
    j["physics_failure_transitions_dropped"] = physics_failure_transitions_dropped_;  // training: not learned from
    if (trainer_) {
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
    deepbin::writeFileAtomically(summary_path, j.dump(2) + '\n');
    logHealth();
    spdlog::info("{} episodes of '{}': mean return {:.3f} +- {:.3f} (95%), {:.2f} episodes/s, {} resends, "
                 "{} no-candidate steps, {} states re-published while waiting for candidates; {} forward passes, "
                 "{} decisions batched (largest batch {}); wrote {}",
                 summary.episodes, options_.policy, summary.mean_return, summary.ci95,
                 wall_s > 0 ? summary.episodes / wall_s : 0.0, resends_, no_candidate_steps_, states_while_waiting_,
                 policy_->forwardPasses(), policy_->batchedDecisions(), policy_->largestBatch(), summary_path.string());
    spdlog::info("busy: busy_s={:.3f} wall_s={:.3f} busy_fraction={:.3f} cpu_s={:.3f} steps={}", busy_s_,
                 process_wall_s, process_wall_s > 0 ? busy_s_ / process_wall_s : 0.0,
                 static_cast<double>(std::clock()) / CLOCKS_PER_SEC, steps_seen_);
  }

  void warnRateLimited(const std::string& text) {
    const std::uint64_t n = ++warnings_;
    if (n <= 10 || (n & (n - 1)) == 0) spdlog::warn("(warning #{}) {}", n, text);
  }

  lcm::LCM& lcm_;
  AgentOptions options_;
  std::string lcm_url_;
  std::unique_ptr<Policy> policy_;
  deepbin::DqnAgent* trainer_ = nullptr;
  std::uint64_t expected_catalog_hash_ = 0;  // 0: whatever the first state says
  std::map<int, WorkerSession> workers_;     // by worker id
  std::vector<int> ready_;                   // workers whose latest state can be decided now
  std::string fatal_error_;  // set in a handler, acted on in run()
  deepbin::LearningCurve curve_{250};
  std::int64_t last_checkpoint_steps_ = 0;
  bool seen_any_state_ = false;
  bool seen_any_candidates_ = false;
  bool catalog_known_ = false;
  std::uint64_t catalog_hash_ = 0;
  std::optional<Clock::time_point> first_wait_;  // first wait for candidates
  Clock::time_point first_state_at_{}, last_progress_{};
  std::vector<deepbin::EpisodeRecord> records_;
  std::vector<int> record_workers_;  // worker of each record
  double busy_s_ = 0.0;              // time in handlers, decisions and learning [s]
  std::uint64_t malformed_messages_ = 0;  // states, candidates, results that failed decoding or validation
  std::uint64_t warnings_ = 0, resends_ = 0, steps_seen_ = 0, no_candidate_steps_ = 0, states_while_waiting_ = 0;
  std::uint64_t attempts_seen_ = 0;
  std::uint64_t physics_failure_transitions_dropped_ = 0;  // training: steps the simulator blew up in
  bool replay_full_logged_ = false;
  std::vector<double> checkpoint_write_s_;                // training: wall time of each save [s]
  std::vector<std::string> resumed_worker_rows_;          // curve_workers.csv rows of the run resumed from
  std::int64_t spare_quota_ = 0;  // evaluation: episodes of lost workers, recorded from any other
};

}  // namespace

/// "worker W" or "workers: any (N expected)", for the start-up log line.
std::string workersText(const AgentOptions& options) {
  return options.workers > 0 ? fmt::format("any ({} expected)", options.workers) : std::to_string(options.worker_id);
}

int main(int argc, char** argv) {
  AgentOptions options;
  CLI::App app{"deepbin_agent: runs a policy against a deepbin_sim (and deepbin_planner) over LCM and writes "
               "evaluation statistics"};
  app.add_option("--lcm-url", options.lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)");
  app.add_flag("--allow-off-host", options.allow_off_host, "accept a udpm URL with ttl != 0 (traffic may leave this host)");
  app.add_option("--policy", options.policy, "policy (random, greedy, greedy_highest need deepbin_planner)")
      ->check(CLI::IsMember(kPolicyNames));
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
  app.add_option("--features", options.features, "training: feature set")->check(CLI::IsMember({"simple", "complete"}));
  app.add_option("--model", options.model, "training: approximator")->check(CLI::IsMember({"mlp", "linear"}));
  app.add_option("--steps", options.train_steps, "training: environment steps in total (a resume counts the earlier ones)")
      ->check(CLI::PositiveNumber);
  app.add_option("--checkpoint-every", options.checkpoint_every, "training: steps between checkpoints")
      ->check(CLI::PositiveNumber);
  app.add_option("--replay-capacity", options.replay_capacity, "training: transitions the replay buffer holds "
                 "(default 100000; a resume keeps the checkpoint's; small for soak tests, so it fills early)")
      ->check(CLI::PositiveNumber);
  app.add_option("--epsilon-decay-steps", options.epsilon_decay_steps,
                 "training: steps over which epsilon goes 1 -> 0.1 (Table 1: 20000; shorter for short runs)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--lr-decay-steps", options.lr_decay_steps, "training: steps over which the learning rate decays")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--resume", options.resume, "training: continue from DIR/checkpoint.bin (and DIR/replay.bin)");
  std::string config_path;
  app.add_option("--config", config_path, "the run's config file (TOML; default: every default): its catalog "
                 "options, gripper and crate (dqn: the catalog's size and hash) and [sim] gamma");
  CLI11_PARSE(app, argc, argv);
  // Large buffers (a checkpoint's replay image, several MB) from mmap, so their memory goes back
  // to the system after each save; glibc's dynamic threshold would otherwise keep them in the
  // heap and the resident size would jump by a replay image for minutes (seen in bench soak).
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
  // A bad config file stops us before anything starts: its error (file:line:column) and exit code 2.
  deepbin::RunConfig run_config;
  try {
    run_config = deepbin::loadRunConfigOrDefaults(config_path);
  } catch (const std::exception& e) {
    std::cerr << "deepbin_agent: " << e.what() << std::endl;
    return 2;
  }
  options.gamma = run_config.sim.gamma;

  tx::installStopSignalHandlers();
  try {
    const tx::ResolvedLcmUrl url = tx::resolveLcmUrl(options.lcm_url, options.allow_off_host);
    lcm::LCM lcm(url.url);
    if (!lcm.good()) {
      spdlog::error("cannot open LCM at '{}' (from {})", url.url, url.source);
      return 1;
    }
    if (options.policy != "dqn") {
      if (options.train || !options.checkpoint.empty()) throw std::invalid_argument("--train and --checkpoint are for --policy dqn");
      std::unique_ptr<Policy> policy = makePolicy(options);
      spdlog::info("policy '{}', {} episodes, worker {}, seed {}, LCM '{}' (from {})", options.policy,
                   options.episodes, workersText(options), options.seed, url.url, url.source);
      Agent agent(lcm, options, url.url, std::move(policy));
      return agent.run();
    }
    const deepbin::Catalog catalog = loadSimulatorCatalog(options.catalog_dir, run_config);
    const int catalog_size = static_cast<int>(catalog.items.size());
    std::unique_ptr<deepbin::DqnAgent> dqn;
    const std::filesystem::path out(options.out_dir);
    if (options.train) {
      if (!options.checkpoint.empty()) throw std::invalid_argument("--train writes DIR/checkpoint.bin; use --resume, not --checkpoint");
      // A run folder that cannot be made fails now (the error names it), not at the first checkpoint.
      std::filesystem::create_directories(out);
      if (options.resume) {
        dqn = std::make_unique<deepbin::DqnAgent>(deepbin::DqnAgent::loadCheckpoint((out / "checkpoint.bin").string(), catalog_size));
        if (dqn->featureKind() != deepbin::parseFeatureKind(options.features) ||
            dqn->modelKind() != deepbin::parseModelKind(options.model)) {
          throw std::invalid_argument(fmt::format("--resume: {} holds features {} / model {}, not the requested {} / {}",
                                                  (out / "checkpoint.bin").string(), deepbin::toString(dqn->featureKind()),
                                                  deepbin::toString(dqn->modelKind()), options.features, options.model));
        }
        if (app.count("--replay-capacity")) {
          spdlog::warn("--replay-capacity is ignored with --resume: the checkpoint's replay capacity is kept");
        }
        if (std::filesystem::exists(out / "replay.bin")) dqn->loadReplay((out / "replay.bin").string());
        spdlog::info("resumed from {} at {} steps, {} updates, {} transitions in replay", (out / "checkpoint.bin").string(),
                     dqn->steps(), dqn->updates(), dqn->replay().size());
      } else {
        deepbin::DqnConfig config;
        config.epsilon_decay_steps = options.epsilon_decay_steps;
        config.lr_decay_steps = options.lr_decay_steps;
        config.replay_capacity = options.replay_capacity;
        dqn = std::make_unique<deepbin::DqnAgent>(config, deepbin::parseFeatureKind(options.features),
                                                  deepbin::parseModelKind(options.model), catalog_size, options.seed);
      }
    } else {
      if (options.checkpoint.empty()) throw std::invalid_argument("--policy dqn needs --checkpoint FILE (or --train)");
      dqn = std::make_unique<deepbin::DqnAgent>(deepbin::DqnAgent::loadCheckpoint(options.checkpoint, catalog_size));
    }
    spdlog::info("policy dqn ({}; features {}, model {}, {} steps trained), worker {}, seed {}, LCM '{}' (from {})",
                 options.train ? fmt::format("training to {} steps", options.train_steps) : "greedy evaluation",
                 deepbin::toString(dqn->featureKind()), deepbin::toString(dqn->modelKind()), dqn->steps(),
                 workersText(options), options.seed, url.url, url.source);
    Agent agent(lcm, options, url.url, std::make_unique<DqnPolicy>(*dqn, options.train, options.seed),
                options.train ? dqn.get() : nullptr, catalog.hash());
    return agent.run();
  } catch (const std::exception& e) {
    spdlog::error("deepbin_agent: {}", e.what());
    return 1;
  }
}
