// Per-episode records of an evaluation, their summary (mean discounted return and clearance
// with Student-t 95% intervals, removals, extraneous items, grasp success rate, action
// efficiency, picks per hour in simulated robot time, speed), and atomic JSON/CSV output.
#pragma once

#include "evaluation/robot_time_model.hpp"
#include "files/atomic_file.hpp"
#include "mdp/pile_types.hpp"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace deepbin {

inline constexpr double kDefaultGamma = 0.9;

/// sum_t gamma^t * rewards[t].
double discountedReturn(const std::vector<double>& rewards, double gamma = kDefaultGamma);

/// Quantile of Student's t distribution with `dof` > 0 degrees of freedom, p in (0, 1).
/// Throws std::invalid_argument for arguments out of range.
double studentTQuantile(double p, double dof);
/// CDF of Student's t distribution (Boost.Math).
double studentTCdf(double t, double dof);

/// Welch's unequal-variance t-test of H0: mean_a = mean_b. t = (mean_a - mean_b) /
/// sqrt(sd_a^2/n_a + sd_b^2/n_b), Welch-Satterthwaite degrees of freedom.
struct WelchTTest {
  double t = 0.0;
  double dof = 0.0;
  double p_greater = 0.0;    // one-sided, H1: mean_a > mean_b  (P(T >= t))
  double p_less = 0.0;       // one-sided, H1: mean_a < mean_b  (P(T <= t))
  double p_two_sided = 0.0;
};
/// From summary figures (sd: sample standard deviations, n - 1). Throws
/// std::invalid_argument when n < 2, an sd is negative/non-finite, or both sds are 0.
WelchTTest welchTTest(double mean_a, double sd_a, int n_a, double mean_b, double sd_b, int n_b);
/// From the samples themselves.
WelchTTest welchTTest(const std::vector<double>& a, const std::vector<double>& b);

/// Paired t-test of H0: mean(a - b) = 0 over pairs (a[i], b[i]), e.g. two policies' returns
/// on the same piles (same seed, worker and episode): t = mean(d) / (sd(d) / sqrt(n)),
/// n - 1 degrees of freedom. Throws std::invalid_argument when the sizes differ, n < 2, a
/// value is not finite, or every difference is the same (sd(d) = 0).
struct PairedTTest {
  int n = 0;
  double mean_difference = 0.0;  // mean(a - b)
  double sd_difference = 0.0;    // sample standard deviation of a - b
  double t = 0.0;
  double dof = 0.0;
  double p_greater = 0.0;        // one-sided, H1: mean(a - b) > 0
  double p_less = 0.0;           // one-sided, H1: mean(a - b) < 0
  double p_two_sided = 0.0;
};
PairedTTest pairedTTest(const std::vector<double>& a, const std::vector<double>& b);

struct EpisodeRecord {
  // The keys that name the pile: PileSim::reset(pile seed, episode_id), the pile seed being
  // workerPileSeed(seed, worker_id) for a simulator worker of a run of `seed`, and `seed` itself
  // when there is no worker (in-process rollouts). Empty when the writer did not know them
  // (files from before these columns, a pile placed by hand).
  std::optional<std::uint64_t> seed;
  std::optional<int> worker_id;
  std::int64_t episode_id = 0;
  int steps = 0;
  double discounted_return = 0.0;    // gamma = 0.9 unless said otherwise
  double undiscounted_return = 0.0;
  int removed = 0;                   // items lifted out (or deleted as stuck)
  int fell_out = 0;                  // extraneous: left the crate unintentionally
  int grasp_attempts = 0;            // steps that tried to remove an item (Grasp or OracleRemove)
  Termination termination = Termination::NotDone;
  double wall_s = 0.0;
  int items_at_start = 0;            // items in the crate after the reset
  int grasp_successes = 0;           // grasp attempts that removed their target
  int pushes = 0;                    // Push steps
  int actions = 0;                   // Grasp, OracleRemove and Push steps (a NoCandidate step is none)
  double clearance = 0.0;            // removed / items_at_start (1 when the crate started empty)
  double robot_time_s = 0.0;         // simulated robot time of the episode (RobotTimeModel)
  /// 3600 * removed / robot_time_s; NaN for no robot time.
  double picksPerHour() const { return deepbin::picksPerHour(removed, robot_time_s); }
};

/// Builds one EpisodeRecord from the step results in order.
class EpisodeAccumulator {
 public:
  /// `items_at_start`: the items in the crate after the reset (the first state's), >= 0.
  /// Throws std::invalid_argument for gamma outside [0, 1], a negative item count or a bad
  /// time model.
  EpisodeAccumulator(std::int64_t episode_id, double gamma, int items_at_start, const RobotTimeModel& time_model = {});
  void addStep(const StepResult& result);
  int steps() const { return static_cast<int>(rewards_.size()); }
  /// The record so far; `wall_s` is passed in by the caller's clock.
  EpisodeRecord record(double wall_s) const;

 private:
  std::int64_t episode_id_;
  double gamma_;
  int items_at_start_;
  RobotTimeModel time_model_;
  std::vector<double> rewards_;
  int removed_ = 0;
  int fell_out_ = 0;
  int grasp_attempts_ = 0;
  int grasp_successes_ = 0;
  int pushes_ = 0;
  double robot_time_s_ = 0.0;
  Termination termination_ = Termination::NotDone;
};

struct EvaluationSummary {
  int episodes = 0;
  double mean_return = 0.0;        // mean discounted return
  double sd_return = 0.0;          // sample standard deviation (n - 1)
  double ci95 = 0.0;               // t_{0.975, n-1} * sd / sqrt(n); NaN when n < 2
  double mean_undiscounted = 0.0;
  double removed_per_episode = 0.0;
  double extraneous_per_episode = 0.0;  // = fell_out_per_episode (the older name)
  double fell_out_per_episode = 0.0;    // items that left the crate unintentionally, per episode
  int grasp_attempts = 0;          // total over all episodes
  double grasp_attempts_per_episode = 0.0;
  int steps = 0;                   // total
  double wall_s = 0.0;             // wall time of the whole evaluation
  double steps_per_s = 0.0;        // steps / wall_s
  // Clearing the bin (VPG's and Dex-Net 4.0's metrics). Ratios are ratios of sums over all
  // episodes; NaN when the denominator is 0.
  double mean_clearance = 0.0;     // mean of removed / items_at_start
  double sd_clearance = 0.0;       // sample standard deviation (n - 1); NaN when n < 2
  double ci95_clearance = 0.0;     // t_{0.975, n-1} * sd / sqrt(n); NaN when n < 2
  double cleared_fraction = 0.0;   // episodes that removed every item at reset / episodes
  int grasp_successes = 0;         // total
  double grasp_success_rate = 0.0; // grasp_successes / grasp_attempts
  int actions = 0;                 // total (grasps, oracle removals, pushes)
  double actions_per_episode = 0.0;
  double action_efficiency = 0.0;  // removed / actions
  int pushes = 0;                  // total
  double pushes_per_episode = 0.0;
  double robot_time_s = 0.0;       // total simulated robot time (RobotTimeModel)
  double picks_per_hour = 0.0;     // 3600 * total removed / robot_time_s
};

/// Summary of `episodes`; `wall_s` is the evaluation's total wall time (not the sum of
/// the episodes' wall times, which leaves out the gaps between them).
EvaluationSummary summarize(const std::vector<EpisodeRecord>& episodes, double wall_s);

/// The summary of recorded episodes kept as running figures (sums, Welford's mean and M2 of
/// the return, termination counts), so a long run need not hold every record. summary() equals
/// summarize() of the same records: the means are the same sums in the same order, the sd
/// differs only by rounding (Welford instead of two passes, ~1e-15 relative).
class EpisodeTotals {
 public:
  void add(const EpisodeRecord& e);
  int episodes() const { return episodes_; }
  EvaluationSummary summary(double wall_s) const;
  /// Recorded episodes by how they ended (toString of the termination).
  const std::map<std::string, std::int64_t>& terminations() const { return terminations_; }

 private:
  int episodes_ = 0;
  double sum_return_ = 0.0, sum_undiscounted_ = 0.0, sum_removed_ = 0.0, sum_fell_ = 0.0;
  double sum_clearance_ = 0.0, sum_robot_time_s_ = 0.0;
  int grasp_attempts_ = 0, steps_ = 0, grasp_successes_ = 0, actions_ = 0, pushes_ = 0, cleared_episodes_ = 0;
  double welford_mean_ = 0.0, welford_m2_ = 0.0;  // of the discounted return
  double clearance_mean_ = 0.0, clearance_m2_ = 0.0;  // Welford's, of the clearance
  std::map<std::string, std::int64_t> terminations_;
};

/// The header line of episodes.csv (with its newline) and one row of it (with its newline).
/// Columns: episode_id, steps, discounted_return, undiscounted_return, removed, fell_out,
/// grasp_attempts, termination (the first eight of before, in their places), items_at_start,
/// grasp_successes, pushes, actions, clearance, robot_time_s, picks_per_hour, seed, worker_id
/// (with episode_id the keys of the pile; an empty cell when unknown), and wall_s last as
/// before: the one column that differs between two runs of the same episodes, so readers that
/// compare rows without their last column keep working.
const std::string& episodesCsvHeader();
std::string episodesCsvRow(const EpisodeRecord& e);
/// One data line of episodes.csv (with or without its newline) back into a record (picks_per_hour
/// is derived, not stored); a line of the 16 columns before seed and worker_id gives a record
/// without them. Throws std::invalid_argument naming the column for a line of another length,
/// a field that is not a number or an unknown termination.
EpisodeRecord parseEpisodesCsvRow(const std::string& line);

/// A CSV file written row by row as the rows happen, into a temporary beside `path`
/// (an AtomicFileWriter's), renamed to `path` by commit(): the file appears whole or not at all,
/// and nothing of it stays in memory. A temporary not committed is removed by the destructor.
class StreamedCsvFile {
 public:
  StreamedCsvFile(std::filesystem::path path, std::string header);
  ~StreamedCsvFile();
  StreamedCsvFile(const StreamedCsvFile&) = delete;
  StreamedCsvFile& operator=(const StreamedCsvFile&) = delete;
  /// Appends `rows` (whole lines with their newlines). A failed write throws at commit().
  void append(const std::string& rows);
  /// Flushes, closes and renames; throws std::runtime_error naming the file when writing failed.
  void commit();
  const std::filesystem::path& path() const { return path_; }

 private:
  void open();
  std::filesystem::path path_;
  std::string header_;
  std::unique_ptr<AtomicFileWriter> writer_;
  bool opened_ = false, failed_ = false;
  std::string failure_;
};

/// Rewrites the CSV `path` atomically (temporary beside it, then rename) as `header`, its
/// first `kept_rows` data lines copied from the current file (streamed, not held), then `tail`
/// (whole lines). Throws std::runtime_error naming the path when the file has fewer rows than
/// `kept_rows` or writing fails; `path` is untouched then.
void rewriteCsvKeepingRows(const std::filesystem::path& path, const std::string& header, std::size_t kept_rows,
                           const std::string& tail);

/// What the summary file says about the run besides the numbers.
struct EvaluationInfo {
  std::string policy;
  std::uint64_t seed = 0;
  std::string lcm_url;
  std::uint64_t catalog_hash = 0;  // written as a hex string
  int worker_id = 0;
  double gamma = kDefaultGamma;
  RobotTimeModel time_model;       // the one robot_time_s and picks_per_hour were computed with
};

/// Writes the summary as one JSON object (keys as in EvaluationSummary plus the info),
/// atomically: a temporary file beside `path`, then rename. Throws std::runtime_error
/// naming the path when writing fails.
void writeSummaryJson(const std::filesystem::path& path, const EvaluationSummary& summary,
                      const EvaluationInfo& info);
/// One header line and one row per episode, atomically as above.
void writeEpisodesCsv(const std::filesystem::path& path, const std::vector<EpisodeRecord>& episodes);

}  // namespace deepbin
