// DQN over candidate grasps (seed §3.6, Table 1): online and target Q networks (optionally an
// ensemble of them, acting on their mean q), experience replay, epsilon-greedy selection,
// linear epsilon/learning-rate schedules, atomic checkpoints.
// Pipeline of observe(): add to replay -> every learn_every steps: build the feature records
// of the transitions added since the last update (ReplayFeatures) -> sample batch -> target
// r + gamma (1 - done) max_a' q_target(s', a') over the masked next candidates -> Huber/MSE
// gradient (prioritized replay: weighted by importance, priorities <- |TD error|^alpha) ->
// optimizer step -> every target_update_every steps: target <- online.
#pragma once

#include "learner/dqn_config.hpp"
#include "learner/q_features.hpp"
#include "learner/q_model.hpp"
#include "learner/replay_buffer.hpp"
#include "learner/replay_features.hpp"

#include <cstdint>
#include <deque>
#include <filesystem>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace deepbin {

/// Prioritized replay's importance weights, in place: draw probabilities p_i from a buffer
/// of `held` transitions become (held p_i)^-beta over the largest of them, so all lie in
/// (0, 1] (beta 0: all 1; beta 1: the skew of the draws is undone exactly).
void toImportanceWeights(std::vector<double>& probabilities, int held, double beta);

/// The replay buffer's settings taken from a DqnConfig (capacity, item/candidate slots, prioritized).
ReplayConfig replayConfigFor(const DqnConfig& config);

/// Thrown by DqnAgent::loadCheckpoint for a file that is missing, truncated, corrupted, of
/// another version, or for another catalog; the message names the file and the problem.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class DqnAgent {
 public:
  /// Throws std::invalid_argument for a bad config or catalog_size < 1. The networks are
  /// initialized from a generator seeded with `seed`; ε-greedy and replay sampling draw
  /// from their own generators derived from `seed`.
  DqnAgent(const DqnConfig& config, FeatureKind features, ModelKind model, int catalog_size, std::uint64_t seed);

  /// Index into `candidates` of the chosen action: with probability ε (explore == true) a
  /// uniformly random candidate, else the one with the largest actionScores (the online q;
  /// first on ties).
  /// ε = epsilonSchedule().value(steps()). Throws std::invalid_argument when empty.
  int selectAction(const PileState& state, const std::vector<ActionFeatures>& candidates, bool explore);
  /// Training's ε draw among `candidates` choices: a uniformly random index with probability
  /// ε, else -1 (what selectAction draws first; the same generator).
  int drawExploration(int candidates);
  /// Online-network q of every candidate (the ensemble's mean).
  std::vector<double> qValues(const PileState& state, const std::vector<ActionFeatures>& candidates);
  /// What greedy choices maximise, per candidate: the members' mean q minus
  /// config().uncertainty_penalty standard deviations of their q (the mean exactly for a
  /// penalty of 0 or a single network).
  std::vector<double> actionScores(const PileState& state, const std::vector<ActionFeatures>& candidates);
  /// The same for every sample of a batch built with featureSpec(); `score` is resized.
  void actionScores(const FeatureBatch& batch, Eigen::VectorXf& score);
  /// The same for every sample of a batch built with featureSpec() (what batched action
  /// choice uses); `q` is resized to batch.samples().
  void onlineQ(const FeatureBatch& batch, Eigen::VectorXf& q);
  /// Target-network max over candidates (the ensemble's mean target q; what a transition into
  /// `state` bootstraps with); 0 for an empty list.
  double targetMaxQ(const PileState& state, const std::vector<ActionFeatures>& candidates);

  /// Adds to replay, counts a step, learns every learn_every steps (once learning_starts
  /// transitions are held), copies online -> target every target_update_every steps.
  void observe(const Transition& transition);
  /// One gradient update of every ensemble member, each on its own sampled batch, now (what
  /// observe() calls); returns the members' mean loss.
  double learnOnce();
  /// TD targets of replay slots for ensemble member `member`: r + gamma * max over the slot's
  /// stored next candidates of its target network (double DQN: argmax by its online
  /// network), r alone when done.
  std::vector<double> tdTargets(const std::vector<int>& slots, int member = 0);

  double lastLoss() const { return last_loss_; }         // mean loss of the last update (NaN before)
  std::int64_t steps() const { return steps_; }          // observe() calls
  std::int64_t updates() const { return updates_; }      // gradient updates
  double epsilon() const;                                // at steps()
  double learningRate() const;                           // at steps()

  const DqnConfig& config() const { return config_; }
  /// Sets config().uncertainty_penalty (how greedy choices weigh the members' disagreement; an
  /// acting setting: training's targets do not use it). Throws std::invalid_argument outside [0, 100].
  void setUncertaintyPenalty(double penalty);
  FeatureKind featureKind() const { return spec_.kind; }
  /// The features the networks read (kind, catalog size, item slots, length unit): build
  /// batches for online()/target() with exactly this spec.
  const FeatureSpec& featureSpec() const { return spec_; }
  ModelKind modelKind() const { return members_.front().online.shape().kind; }
  int catalogSize() const { return spec_.catalog_size; }
  int ensembleSize() const { return static_cast<int>(members_.size()); }
  /// Ensemble member `member`'s networks (member 0: the only one by default). Throws
  /// std::out_of_range for another index.
  QModel& online(int member = 0) { return memberAt(member).online; }
  QModel& target(int member = 0) { return memberAt(member).target; }
  ReplayBuffer& replay() { return replay_; }
  const ReplayBuffer& replay() const { return replay_; }
  /// The replay's transitions as feature records (what updates read; synced at each update).
  const ReplayFeatures& replayFeatures() const { return replay_features_; }
  /// target <- online for every member (one assignment of the flat parameter vector each).
  void syncTarget();

  /// One file: magic, version, config, kinds, catalog size, counters (steps, updates; the
  /// ε/lr schedule positions follow from steps), generators, online and target parameters,
  /// optimizer state, FNV-1a-64 checksum. Atomic: temporary file, fsync, rename, fsync
  /// folder, so a kill at any moment leaves the previous complete file. The replay buffer
  /// is not included (see saveReplay). Throws std::runtime_error naming the path.
  void saveCheckpoint(const std::string& path) const;
  /// Throws CheckpointError (file and problem named). `expected_catalog_size` >= 0 also
  /// rejects a checkpoint for another catalog size. Reads versions 1 (before the features'
  /// length unit: metres), 2 (before prioritized replay: off) and 3.
  static DqnAgent loadCheckpoint(const std::string& path, int expected_catalog_size = -1);
  /// The replay buffer in its own file (ReplayBuffer::save/load), for exact resumes.
  void saveReplay(const std::string& path) const { replay_.save(path); }
  void loadReplay(const std::string& path);

 private:
  struct Member {
    QModel online, target;
    std::unique_ptr<Optimizer> optimizer;
    Eigen::VectorXf gradient;  // scratch, zero in the first-layer state columns between updates
  };
  Member& memberAt(int member);
  /// Mean over the members of the online (or target) networks' q for every sample.
  void meanQ(bool target, const FeatureBatch& batch, Eigen::VectorXf& q);
  /// Fills td_target_ for the sampled slots with member `m`'s target network.
  void computeTargets(const std::vector<int>& slots, Member& m);
  /// One update of one member; returns its loss.
  double learnMember(Member& m);

  DqnConfig config_;
  FeatureSpec spec_;
  FeatureBuilder features_;
  std::vector<Member> members_;
  ReplayBuffer replay_;
  ReplayFeatures replay_features_;  // replay_'s transitions as feature blocks (synced before learning)
  std::uint64_t seed_ = 0;
  std::mt19937_64 init_rng_;
  std::mt19937_64 explore_rng_;
  std::mt19937_64 replay_rng_;
  std::int64_t steps_ = 0;
  std::int64_t updates_ = 0;
  double last_loss_;
  // scratch
  FeatureBatch batch_, next_batch_;
  Eigen::MatrixXf member_qs_;  // (samples x members) for actionScores
  Eigen::VectorXf q_, member_q_, next_q_, next_online_q_, dq_, td_target_;
  std::vector<int> next_sample_owner_;
  std::vector<int> slots_;
  std::vector<double> probabilities_;
};

/// Running average over the last `window` episode returns (Table 1: 250) and the curve of
/// one row per episode, for the learning-curve CSV.
class LearningCurve {
 public:
  struct Row {
    std::int64_t episode = 0;
    std::int64_t step = 0;          // agent steps at the end of the episode
    double episode_return = 0.0;    // discounted return
    double running_average = 0.0;   // over the last min(window, episodes) returns
    double epsilon = 0.0;
    double loss = 0.0;              // last loss
  };
  /// Rows already written to curve.csv are kept in memory only up to the last
  /// `kept_written_rows` (for the log and tests): a long run's memory stays bounded.
  explicit LearningCurve(int window = 250, std::size_t kept_written_rows = 256);
  /// Appends one episode; returns the new running average.
  double addEpisode(std::int64_t step, double episode_return, double epsilon = 0.0, double loss = 0.0);
  double runningAverage() const;   // NaN before the first episode
  int window() const { return window_; }
  /// Episodes so far (also those no longer held in rows()).
  std::int64_t episodes() const { return episodes_; }
  /// The latest rows: every row not yet written, and up to kept_written_rows written ones
  /// (rows().front().episode is the first one held).
  const std::deque<Row>& rows() const { return rows_; }
  /// Rows that are in the curve.csv file already (written by writeCsv, or reloaded on resume).
  std::int64_t writtenRows() const { return written_rows_; }
  /// Declares every row so far to be in the file already (after a resume reloaded them from it).
  void markWritten();
  /// "episode,step,return,running_average,epsilon,loss" and one line per row, atomically:
  /// the first writtenRows() data lines are copied from the file at `path` itself (the one this
  /// curve was written to or reloaded from; later lines there are cut), the newer rows appended.
  void writeCsv(const std::filesystem::path& path);

 private:
  void trimWritten();
  int window_;
  std::size_t kept_written_rows_;
  std::deque<double> last_;
  double sum_ = 0.0;
  std::int64_t episodes_ = 0, written_rows_ = 0;
  std::deque<Row> rows_;
};

}  // namespace deepbin
