// Per-episode records of an evaluation, their summary (mean discounted return with a
// Student-t 95% interval, removals, extraneous items, speed), and atomic JSON/CSV output.
#pragma once

#include "sim/pile_sim.hpp"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace deepbin {

inline constexpr double kDefaultGamma = 0.9;

/// sum_t gamma^t * rewards[t].
double discountedReturn(const std::vector<double>& rewards, double gamma = kDefaultGamma);

/// Quantile of Student's t distribution with `dof` > 0 degrees of freedom, p in (0, 1).
/// Throws std::invalid_argument for arguments out of range.
double studentTQuantile(double p, double dof);
/// CDF of Student's t distribution (via the regularized incomplete beta function).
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
  std::int64_t episode_id = 0;
  int steps = 0;
  double discounted_return = 0.0;    // gamma = 0.9 unless said otherwise
  double undiscounted_return = 0.0;
  int removed = 0;                   // items lifted out (or deleted as stuck)
  int fell_out = 0;                  // extraneous: left the crate unintentionally
  int grasp_attempts = 0;            // steps that tried to remove an item (Grasp or OracleRemove)
  Termination termination = Termination::NotDone;
  double wall_s = 0.0;
};

/// Builds one EpisodeRecord from the step results in order.
class EpisodeAccumulator {
 public:
  explicit EpisodeAccumulator(std::int64_t episode_id, double gamma = kDefaultGamma);
  void addStep(const StepResult& result);
  int steps() const { return static_cast<int>(rewards_.size()); }
  /// The record so far; `wall_s` is passed in by the caller's clock.
  EpisodeRecord record(double wall_s) const;

 private:
  std::int64_t episode_id_;
  double gamma_;
  std::vector<double> rewards_;
  int removed_ = 0;
  int fell_out_ = 0;
  int grasp_attempts_ = 0;
  Termination termination_ = Termination::NotDone;
};

struct EvaluationSummary {
  int episodes = 0;
  double mean_return = 0.0;        // mean discounted return
  double sd_return = 0.0;          // sample standard deviation (n - 1)
  double ci95 = 0.0;               // t_{0.975, n-1} * sd / sqrt(n); NaN when n < 2
  double mean_undiscounted = 0.0;
  double removed_per_episode = 0.0;
  double extraneous_per_episode = 0.0;
  int grasp_attempts = 0;          // total over all episodes
  double grasp_attempts_per_episode = 0.0;
  int steps = 0;                   // total
  double wall_s = 0.0;             // wall time of the whole evaluation
  double steps_per_s = 0.0;        // steps / wall_s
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
  int grasp_attempts_ = 0, steps_ = 0;
  double welford_mean_ = 0.0, welford_m2_ = 0.0;  // of the discounted return
  std::map<std::string, std::int64_t> terminations_;
};

/// The header line of episodes.csv (with its newline) and one row of it (with its newline).
const std::string& episodesCsvHeader();
std::string episodesCsvRow(const EpisodeRecord& e);

/// A CSV file written row by row as the rows happen, into a temporary beside `path`
/// (`path`.partial.<pid>), renamed to `path` by commit(): the file appears whole or not at all,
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
  std::filesystem::path path_, tmp_;
  std::string header_;
  std::ofstream out_;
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
};

/// Writes the summary as one JSON object (keys as in EvaluationSummary plus the info),
/// atomically: a temporary file beside `path`, then rename. Throws std::runtime_error
/// naming the path when writing fails.
void writeSummaryJson(const std::filesystem::path& path, const EvaluationSummary& summary,
                      const EvaluationInfo& info);
/// One header line and one row per episode, atomically as above.
void writeEpisodesCsv(const std::filesystem::path& path, const std::vector<EpisodeRecord>& episodes);

/// Writes `contents` to `path` through a temporary file and a rename.
void writeFileAtomically(const std::filesystem::path& path, const std::string& contents);

}  // namespace deepbin
