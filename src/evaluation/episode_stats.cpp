// Episode records, evaluation summary with Student-t intervals, atomic JSON/CSV writers and
// the episodes.csv row parser.
#include "evaluation/episode_stats.hpp"

#include "files/atomic_file.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <system_error>

#include <boost/math/distributions/students_t.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

namespace deepbin {

double studentTCdf(double t, double dof) {
  if (!(dof > 0.0) || !std::isfinite(dof)) throw std::invalid_argument(fmt::format("studentTCdf: dof = {} must be > 0", dof));
  if (std::isnan(t)) throw std::invalid_argument("studentTCdf: t is NaN");
  if (std::isinf(t)) return t > 0.0 ? 1.0 : 0.0;
  return boost::math::cdf(boost::math::students_t(dof), t);
}

double studentTQuantile(double p, double dof) {
  if (!(p > 0.0 && p < 1.0)) throw std::invalid_argument(fmt::format("studentTQuantile: p = {} must be in (0, 1)", p));
  if (!(dof > 0.0) || !std::isfinite(dof)) {
    throw std::invalid_argument(fmt::format("studentTQuantile: dof = {} must be > 0", dof));
  }
  return boost::math::quantile(boost::math::students_t(dof), p);
}

double discountedReturn(const std::vector<double>& rewards, double gamma) {
  double total = 0.0;
  double weight = 1.0;
  for (double r : rewards) {
    total += weight * r;
    weight *= gamma;
  }
  return total;
}

EpisodeAccumulator::EpisodeAccumulator(std::int64_t episode_id, double gamma, int items_at_start,
                                       const RobotTimeModel& time_model)
    : episode_id_(episode_id), gamma_(gamma), items_at_start_(items_at_start), time_model_(time_model) {
  if (!(gamma >= 0.0 && gamma <= 1.0)) throw std::invalid_argument(fmt::format("EpisodeAccumulator: gamma = {} not in [0, 1]", gamma));
  if (items_at_start < 0) {
    throw std::invalid_argument(fmt::format("EpisodeAccumulator: items_at_start = {} is negative", items_at_start));
  }
  time_model_.validate();
}

void EpisodeAccumulator::addStep(const StepResult& result) {
  if (termination_ != Termination::NotDone) {
    throw std::logic_error(fmt::format("episode {}: step added after the episode ended ({})", episode_id_,
                                       toString(termination_)));
  }
  rewards_.push_back(result.reward);
  removed_ += static_cast<int>(result.removed_ids.size());
  fell_out_ += static_cast<int>(result.fell_out_ids.size());
  switch (result.action_kind) {
    case GraspAction::Kind::Grasp:
    case GraspAction::Kind::OracleRemove:
      ++grasp_attempts_;
      if (!result.removed_ids.empty()) ++grasp_successes_;
      break;
    case GraspAction::Kind::Push:
      ++pushes_;
      break;
    case GraspAction::Kind::NoCandidate:
      break;
  }
  robot_time_s_ += time_model_.stepTime_s(result);
  if (result.done) termination_ = result.termination;
}

EpisodeRecord EpisodeAccumulator::record(double wall_s) const {
  EpisodeRecord r;
  r.episode_id = episode_id_;
  r.steps = steps();
  r.discounted_return = discountedReturn(rewards_, gamma_);
  r.undiscounted_return = discountedReturn(rewards_, 1.0);
  r.removed = removed_;
  r.fell_out = fell_out_;
  r.grasp_attempts = grasp_attempts_;
  r.termination = termination_;
  r.wall_s = wall_s;
  r.items_at_start = items_at_start_;
  r.grasp_successes = grasp_successes_;
  r.pushes = pushes_;
  r.actions = grasp_attempts_ + pushes_;
  r.clearance = items_at_start_ > 0 ? static_cast<double>(removed_) / items_at_start_ : 1.0;
  r.robot_time_s = robot_time_s_;
  return r;
}

EvaluationSummary summarize(const std::vector<EpisodeRecord>& episodes, double wall_s) {
  EpisodeTotals totals;
  for (const EpisodeRecord& e : episodes) totals.add(e);
  return totals.summary(wall_s);
}

void writeSummaryJson(const std::filesystem::path& path, const EvaluationSummary& s, const EvaluationInfo& info) {
  nlohmann::ordered_json j;  // NaN (e.g. ci95 of one episode) is written as null
  j["policy"] = info.policy;
  j["episodes"] = s.episodes;
  j["gamma"] = info.gamma;
  j["mean_return"] = s.mean_return;
  j["ci95"] = s.ci95;
  j["sd_return"] = s.sd_return;
  j["mean_undiscounted"] = s.mean_undiscounted;
  j["removed_per_episode"] = s.removed_per_episode;
  j["extraneous_per_episode"] = s.extraneous_per_episode;
  j["grasp_attempts"] = s.grasp_attempts;
  j["grasp_attempts_per_episode"] = s.grasp_attempts_per_episode;
  j["steps"] = s.steps;
  j["wall_s"] = s.wall_s;
  j["steps_per_s"] = s.steps_per_s;
  j["mean_clearance"] = s.mean_clearance;
  j["ci95_clearance"] = s.ci95_clearance;
  j["sd_clearance"] = s.sd_clearance;
  j["cleared_fraction"] = s.cleared_fraction;
  j["grasp_successes"] = s.grasp_successes;
  j["grasp_success_rate"] = s.grasp_success_rate;
  j["actions"] = s.actions;
  j["actions_per_episode"] = s.actions_per_episode;
  j["action_efficiency"] = s.action_efficiency;
  j["pushes"] = s.pushes;
  j["pushes_per_episode"] = s.pushes_per_episode;
  j["fell_out_per_episode"] = s.fell_out_per_episode;
  j["robot_time_s"] = s.robot_time_s;
  j["picks_per_hour"] = s.picks_per_hour;
  const RobotTimeModel& m = info.time_model;
  j["robot_time_model"] = {{"sense_plan_s", m.sense_plan_s}, {"approach_s", m.approach_s}, {"close_s", m.close_s},
                           {"lift_s", m.lift_s},             {"place_s", m.place_s},       {"return_s", m.return_s},
                           {"push_s", m.push_s},             {"retreat_s", m.retreat_s}};
  j["seed"] = info.seed;
  j["worker_id"] = info.worker_id;
  j["lcm_url"] = info.lcm_url;
  j["catalog_hash"] = fmt::format("{:016x}", info.catalog_hash);
  writeFileAtomically(path, j.dump(2) + "\n");
}

const std::string& episodesCsvHeader() {
  static const std::string header =
      "episode_id,steps,discounted_return,undiscounted_return,removed,fell_out,grasp_attempts,termination,"
      "items_at_start,grasp_successes,pushes,actions,clearance,robot_time_s,picks_per_hour,seed,worker_id,wall_s\n";
  return header;
}

std::string episodesCsvRow(const EpisodeRecord& e) {
  const auto cell = [](const auto& key) { return key ? fmt::format("{}", *key) : std::string(); };
  // {} of a double is its shortest round-trip decimal: the parser gets the same bits back.
  return fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", e.episode_id, e.steps,
                     e.discounted_return, e.undiscounted_return, e.removed, e.fell_out, e.grasp_attempts,
                     toString(e.termination), e.items_at_start, e.grasp_successes, e.pushes, e.actions, e.clearance,
                     e.robot_time_s, e.picksPerHour(), cell(e.seed), cell(e.worker_id), e.wall_s);
}

namespace {

template <typename T>
T parseCsvField(const std::string& field, const char* column) {
  T value{};
  const char* end = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(field.data(), end, value);
  if (ec != std::errc() || ptr != end || field.empty()) {
    throw std::invalid_argument(fmt::format("episodes.csv row: {} = '{}' is not a number", column, field));
  }
  return value;
}

Termination parseTermination(const std::string& text) {
  if (text == "failed_grasps") return Termination::NoRemovalStreak;  // the name before pushes
  for (int code = static_cast<int>(Termination::NotDone); code <= static_cast<int>(Termination::StepLimit); ++code) {
    if (text == toString(static_cast<Termination>(code))) return static_cast<Termination>(code);
  }
  throw std::invalid_argument(fmt::format("episodes.csv row: termination = '{}' is not a known termination", text));
}

}  // namespace

EpisodeRecord parseEpisodesCsvRow(const std::string& line) {
  std::string text = line;
  if (!text.empty() && text.back() == '\n') text.pop_back();
  std::vector<std::string> cells;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    cells.push_back(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  constexpr std::size_t kColumns = 18, kColumnsWithoutPileKeys = 16;
  if (cells.size() != kColumns && cells.size() != kColumnsWithoutPileKeys) {
    throw std::invalid_argument(fmt::format("episodes.csv row '{}': {} fields, expected {} (or {} without seed and "
                                            "worker_id)",
                                            text, cells.size(), kColumns, kColumnsWithoutPileKeys));
  }
  EpisodeRecord e;
  e.episode_id = parseCsvField<std::int64_t>(cells[0], "episode_id");
  e.steps = parseCsvField<int>(cells[1], "steps");
  e.discounted_return = parseCsvField<double>(cells[2], "discounted_return");
  e.undiscounted_return = parseCsvField<double>(cells[3], "undiscounted_return");
  e.removed = parseCsvField<int>(cells[4], "removed");
  e.fell_out = parseCsvField<int>(cells[5], "fell_out");
  e.grasp_attempts = parseCsvField<int>(cells[6], "grasp_attempts");
  e.termination = parseTermination(cells[7]);
  e.items_at_start = parseCsvField<int>(cells[8], "items_at_start");
  e.grasp_successes = parseCsvField<int>(cells[9], "grasp_successes");
  e.pushes = parseCsvField<int>(cells[10], "pushes");
  e.actions = parseCsvField<int>(cells[11], "actions");
  e.clearance = parseCsvField<double>(cells[12], "clearance");
  e.robot_time_s = parseCsvField<double>(cells[13], "robot_time_s");
  // cells[14], picks_per_hour, is derived from removed and robot_time_s.
  if (cells.size() == kColumns) {
    if (!cells[15].empty()) e.seed = parseCsvField<std::uint64_t>(cells[15], "seed");
    if (!cells[16].empty()) e.worker_id = parseCsvField<int>(cells[16], "worker_id");
  }
  e.wall_s = parseCsvField<double>(cells.back(), "wall_s");
  return e;
}

void writeEpisodesCsv(const std::filesystem::path& path, const std::vector<EpisodeRecord>& episodes) {
  std::string csv = episodesCsvHeader();
  for (const EpisodeRecord& e : episodes) csv += episodesCsvRow(e);
  writeFileAtomically(path, csv);
}

void EpisodeTotals::add(const EpisodeRecord& e) {
  ++episodes_;
  // The same sums, in the same order, as summarize(): the means come out bit for bit the same.
  sum_return_ += e.discounted_return;
  sum_undiscounted_ += e.undiscounted_return;
  sum_removed_ += e.removed;
  sum_fell_ += e.fell_out;
  grasp_attempts_ += e.grasp_attempts;
  steps_ += e.steps;
  sum_clearance_ += e.clearance;
  sum_robot_time_s_ += e.robot_time_s;
  grasp_successes_ += e.grasp_successes;
  actions_ += e.actions;
  pushes_ += e.pushes;
  if (e.removed >= e.items_at_start) ++cleared_episodes_;
  const double delta = e.discounted_return - welford_mean_;
  welford_mean_ += delta / episodes_;
  welford_m2_ += delta * (e.discounted_return - welford_mean_);
  const double clearance_delta = e.clearance - clearance_mean_;
  clearance_mean_ += clearance_delta / episodes_;
  clearance_m2_ += clearance_delta * (e.clearance - clearance_mean_);
  ++terminations_[toString(e.termination)];
}

EvaluationSummary EpisodeTotals::summary(double wall_s) const {
  EvaluationSummary s;
  s.episodes = episodes_;
  s.wall_s = wall_s;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (episodes_ == 0) {
    s.mean_return = s.sd_return = s.ci95 = s.mean_undiscounted = nan;
    s.removed_per_episode = s.extraneous_per_episode = s.fell_out_per_episode = s.grasp_attempts_per_episode = nan;
    s.mean_clearance = s.sd_clearance = s.ci95_clearance = s.cleared_fraction = nan;
    s.grasp_success_rate = s.actions_per_episode = s.action_efficiency = s.pushes_per_episode = s.picks_per_hour = nan;
    return s;
  }
  const double n = static_cast<double>(episodes_);
  s.grasp_attempts = grasp_attempts_;
  s.steps = steps_;
  s.mean_return = sum_return_ / n;
  s.mean_undiscounted = sum_undiscounted_ / n;
  s.removed_per_episode = sum_removed_ / n;
  s.extraneous_per_episode = sum_fell_ / n;
  s.grasp_attempts_per_episode = s.grasp_attempts / n;
  s.fell_out_per_episode = s.extraneous_per_episode;
  s.mean_clearance = sum_clearance_ / n;
  s.cleared_fraction = cleared_episodes_ / n;
  s.grasp_successes = grasp_successes_;
  s.grasp_success_rate = grasp_attempts_ > 0 ? static_cast<double>(grasp_successes_) / grasp_attempts_ : nan;
  s.actions = actions_;
  s.actions_per_episode = actions_ / n;
  s.action_efficiency = actions_ > 0 ? sum_removed_ / actions_ : nan;
  s.pushes = pushes_;
  s.pushes_per_episode = pushes_ / n;
  s.robot_time_s = sum_robot_time_s_;
  s.picks_per_hour = picksPerHour(sum_removed_, sum_robot_time_s_);
  if (episodes_ >= 2) {
    const double t = studentTQuantile(0.975, n - 1.0);
    s.sd_return = std::sqrt(std::max(0.0, welford_m2_) / (n - 1.0));
    s.ci95 = t * s.sd_return / std::sqrt(n);
    s.sd_clearance = std::sqrt(std::max(0.0, clearance_m2_) / (n - 1.0));
    s.ci95_clearance = t * s.sd_clearance / std::sqrt(n);
  } else {
    s.sd_return = s.ci95 = s.sd_clearance = s.ci95_clearance = nan;
  }
  s.steps_per_s = wall_s > 0.0 ? s.steps / wall_s : nan;
  return s;
}

StreamedCsvFile::StreamedCsvFile(std::filesystem::path path, std::string header)
    : path_(std::move(path)), header_(std::move(header)) {}

// Not committed (the run did not finish): the writer removes its temporary; `path` is untouched.
StreamedCsvFile::~StreamedCsvFile() = default;

void StreamedCsvFile::open() {
  opened_ = true;
  if (path_.has_parent_path()) {
    std::error_code ignored;
    std::filesystem::create_directories(path_.parent_path(), ignored);
  }
  try {
    writer_ = std::make_unique<AtomicFileWriter>(path_);
    writer_->append(header_);
  } catch (const FileError& e) {
    failed_ = true;
    failure_ = e.what();
    writer_.reset();
  }
}

void StreamedCsvFile::append(const std::string& rows) {
  if (!opened_) open();
  if (failed_) return;
  try {
    writer_->append(rows);
  } catch (const FileError& e) {
    failed_ = true;
    failure_ = e.what();
    writer_.reset();
  }
}

void StreamedCsvFile::commit() {
  if (!opened_) open();
  opened_ = false;
  std::unique_ptr<AtomicFileWriter> writer = std::move(writer_);
  if (failed_) throw FileError(failure_);
  writer->commit();
}

void rewriteCsvKeepingRows(const std::filesystem::path& path, const std::string& header, std::size_t kept_rows,
                           const std::string& tail) {
  AtomicFileWriter out(path);  // until commit(), `path` is untouched
  out.append(header);
  if (kept_rows > 0) {
    std::ifstream in(path, std::ios::binary);
    std::string line;
    std::size_t copied = 0;
    if (in && std::getline(in, line)) {  // (its header)
      while (copied < kept_rows && std::getline(in, line)) {
        out.append(line + '\n');
        ++copied;
      }
    }
    if (copied < kept_rows) {
      throw FileError(fmt::format("'{}' has {} data rows, expected at least {} (written earlier by this run): not "
                                  "rewritten", path.string(), copied, kept_rows));
    }
  }
  out.append(tail);
  out.commit();
}

WelchTTest welchTTest(double mean_a, double sd_a, int n_a, double mean_b, double sd_b, int n_b) {
  if (n_a < 2 || n_b < 2) throw std::invalid_argument(fmt::format("welchTTest: n_a = {}, n_b = {}: both must be >= 2", n_a, n_b));
  if (!(sd_a >= 0.0) || !(sd_b >= 0.0) || !std::isfinite(sd_a) || !std::isfinite(sd_b)) {
    throw std::invalid_argument(fmt::format("welchTTest: sd_a = {}, sd_b = {}: must be finite and >= 0", sd_a, sd_b));
  }
  if (!std::isfinite(mean_a) || !std::isfinite(mean_b)) {
    throw std::invalid_argument(fmt::format("welchTTest: mean_a = {}, mean_b = {}: must be finite", mean_a, mean_b));
  }
  const double va = sd_a * sd_a / n_a;
  const double vb = sd_b * sd_b / n_b;
  if (va + vb <= 0.0) throw std::invalid_argument("welchTTest: both standard deviations are 0");
  WelchTTest r;
  r.t = (mean_a - mean_b) / std::sqrt(va + vb);
  r.dof = (va + vb) * (va + vb) / (va * va / (n_a - 1) + vb * vb / (n_b - 1));
  r.p_less = studentTCdf(r.t, r.dof);
  r.p_greater = studentTCdf(-r.t, r.dof);
  r.p_two_sided = std::min(1.0, 2.0 * std::min(r.p_less, r.p_greater));
  return r;
}

WelchTTest welchTTest(const std::vector<double>& a, const std::vector<double>& b) {
  auto moments = [](const std::vector<double>& v, const char* name) {
    if (v.size() < 2) throw std::invalid_argument(fmt::format("welchTTest: sample {} has {} values, needs >= 2", name, v.size()));
    double mean = 0.0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(v.size());
    double ss = 0.0;
    for (double x : v) ss += (x - mean) * (x - mean);
    return std::pair<double, double>(mean, std::sqrt(ss / static_cast<double>(v.size() - 1)));
  };
  const auto [ma, sa] = moments(a, "a");
  const auto [mb, sb] = moments(b, "b");
  return welchTTest(ma, sa, static_cast<int>(a.size()), mb, sb, static_cast<int>(b.size()));
}

PairedTTest pairedTTest(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) {
    throw std::invalid_argument(fmt::format("pairedTTest: {} values against {}: the pairs need equal sizes", a.size(), b.size()));
  }
  if (a.size() < 2) throw std::invalid_argument(fmt::format("pairedTTest: {} pairs, needs >= 2", a.size()));
  PairedTTest r;
  r.n = static_cast<int>(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(a[i]) || !std::isfinite(b[i])) {
      throw std::invalid_argument(fmt::format("pairedTTest: pair {} ({}, {}) is not finite", i, a[i], b[i]));
    }
    r.mean_difference += a[i] - b[i];
  }
  r.mean_difference /= r.n;
  double ss = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) ss += (a[i] - b[i] - r.mean_difference) * (a[i] - b[i] - r.mean_difference);
  r.sd_difference = std::sqrt(ss / (r.n - 1));
  if (!(r.sd_difference > 0.0)) throw std::invalid_argument("pairedTTest: every difference is the same (sd = 0)");
  r.t = r.mean_difference / (r.sd_difference / std::sqrt(static_cast<double>(r.n)));
  r.dof = r.n - 1;
  r.p_less = studentTCdf(r.t, r.dof);
  r.p_greater = studentTCdf(-r.t, r.dof);
  r.p_two_sided = std::min(1.0, 2.0 * std::min(r.p_less, r.p_greater));
  return r;
}

}  // namespace deepbin
