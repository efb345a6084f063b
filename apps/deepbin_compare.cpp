// deepbin_compare: the Table-2-style comparison of evaluations. Reads DIR/summary.json and
// DIR/episodes.csv of each evaluation, prints policy, mean return, ci95 and n beside the
// paper's value, the bin-clearing metrics (clearance with its ci95, grasp success rate, action
// efficiency, fell out and pushes per episode, picks per hour in robot time), Welch t-tests
// between every pair (one- and two-tailed), paired t-tests where two evaluations ran the
// same piles (same seed, catalog and config but [learner] and [metrics]: episodes matched by
// worker and episode id from episodes.csv's seed and worker_id columns, or for files without
// them from episode_workers.csv), the check of the paper's baseline
// ordering, and writes compare.md, compare.json and a gnuplot bar chart
// script (compare.gp + compare.dat; `gnuplot compare.gp` renders compare.png, like Fig. 6).
#include "config/config_identity.hpp"
#include "evaluation/episode_stats.hpp"
#include "evaluation/paper_ordering.hpp"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <type_traits>
#include <vector>

namespace {

namespace fs = std::filesystem;

/// Average total reward of seed Table 2 (500 episodes each).
const std::map<std::string, double> kPaperTable2 = {
    {"highest", 4.9}, {"greedy_highest", -0.55}, {"greedy", -8.2}, {"random", -9.6}, {"lowest", -13.8}};
constexpr double kSignificance = 0.05;

/// The bin-clearing metrics of one evaluation, from the columns of its episodes.csv (ratios
/// are ratios of sums over the episodes; NaN when a denominator is 0).
struct ClearingMetrics {
  double mean_clearance = 0.0, ci95_clearance = 0.0;  // ci95 NaN for < 2 episodes
  double grasp_success_rate = 0.0;    // grasp_successes / grasp_attempts
  double action_efficiency = 0.0;     // removed / actions
  double fell_out_per_episode = 0.0;
  double pushes_per_episode = 0.0;
  double picks_per_hour = 0.0;        // 3600 * removed / robot_time_s
};

struct Evaluation {
  std::string label;   // policy name, made unique with the folder name when repeated
  std::string policy;
  fs::path dir;
  std::vector<double> returns;  // discounted return per episode, from episodes.csv
  double mean = 0.0, sd = 0.0, ci95 = 0.0;
  std::optional<ClearingMetrics> clearing;  // none for an episodes.csv from before these columns
  double wall_s = 0.0;
  // What makes two evaluations' piles the same: the pile of (worker, episode) depends on the
  // seed, the catalog and the simulator/planner config; empty when a part is missing.
  std::string pile_identity;
  std::map<std::pair<int, std::int64_t>, double> by_episode;  // (worker, episode) -> return
};

std::string readText(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("cannot read '{}'", path.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The columns of episodes.csv that compare reads: discounted_return (required) and the
/// bin-clearing ones (all of them or none).
const std::vector<std::string> kClearingColumns = {"removed", "fell_out", "grasp_attempts", "grasp_successes",
                                                   "pushes", "actions", "clearance", "robot_time_s"};

/// Numeric columns of episodes.csv by name: discounted_return always, the clearing columns when
/// the header has every one of them. Every cell read must be a finite number.
std::map<std::string, std::vector<double>> readEpisodeColumns(const fs::path& csv_path) {
  std::istringstream csv(readText(csv_path));
  std::string line;
  if (!std::getline(csv, line)) throw std::runtime_error(fmt::format("'{}': empty file", csv_path.string()));
  std::vector<std::string> header;
  {
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) header.push_back(cell);
  }
  const auto indexOf = [&](const std::string& name) -> std::optional<std::size_t> {
    const auto column = std::find(header.begin(), header.end(), name);
    if (column == header.end()) return std::nullopt;
    return static_cast<std::size_t>(column - header.begin());
  };
  std::vector<std::pair<std::string, std::size_t>> wanted;
  if (const auto index = indexOf("discounted_return")) {
    wanted.emplace_back("discounted_return", *index);
  } else {
    throw std::runtime_error(fmt::format("'{}': no column 'discounted_return' in the header '{}'", csv_path.string(), line));
  }
  const bool has_clearing = std::all_of(kClearingColumns.begin(), kClearingColumns.end(),
                                        [&](const std::string& name) { return indexOf(name).has_value(); });
  if (has_clearing) {
    for (const std::string& name : kClearingColumns) wanted.emplace_back(name, *indexOf(name));
  }
  std::map<std::string, std::vector<double>> columns;
  for (const auto& [name, index] : wanted) columns[name];
  int line_number = 1;
  while (std::getline(csv, line)) {
    ++line_number;
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
    if (cells.size() != header.size()) {
      throw std::runtime_error(fmt::format("'{}' line {}: {} cells, header has {}", csv_path.string(), line_number,
                                           cells.size(), header.size()));
    }
    for (const auto& [name, index] : wanted) {
      std::size_t used = 0;
      double value = 0.0;
      try {
        value = std::stod(cells[index], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != cells[index].size() || !std::isfinite(value)) {
        throw std::runtime_error(fmt::format("'{}' line {}: {} '{}' is not a finite number", csv_path.string(),
                                             line_number, name, cells[index]));
      }
      columns[name].push_back(value);
    }
  }
  return columns;
}

double sumOf(const std::vector<double>& values) {
  double sum = 0.0;
  for (double v : values) sum += v;
  return sum;
}

/// The metrics of the clearing columns of episodes.csv (`columns` has them all).
ClearingMetrics clearingMetrics(const std::map<std::string, std::vector<double>>& columns) {
  const std::vector<double>& clearance = columns.at("clearance");
  const double n = static_cast<double>(clearance.size());
  const double nan = std::nan("");
  ClearingMetrics m;
  m.mean_clearance = sumOf(clearance) / n;
  if (clearance.size() >= 2) {
    double ss = 0.0;
    for (double c : clearance) ss += (c - m.mean_clearance) * (c - m.mean_clearance);
    m.ci95_clearance = deepbin::studentTQuantile(0.975, n - 1.0) * std::sqrt(ss / (n - 1.0)) / std::sqrt(n);
  } else {
    m.ci95_clearance = nan;
  }
  const double removed = sumOf(columns.at("removed")), attempts = sumOf(columns.at("grasp_attempts"));
  const double actions = sumOf(columns.at("actions"));
  m.grasp_success_rate = attempts > 0 ? sumOf(columns.at("grasp_successes")) / attempts : nan;
  m.action_efficiency = actions > 0 ? removed / actions : nan;
  m.fell_out_per_episode = sumOf(columns.at("fell_out")) / n;
  m.pushes_per_episode = sumOf(columns.at("pushes")) / n;
  m.picks_per_hour = deepbin::picksPerHour(removed, sumOf(columns.at("robot_time_s")));
  return m;
}

/// The MDP identity of a run folder's config.toml (config/config_identity.hpp: every table but
/// [learner] and [metrics], from the parsed values); empty when it cannot be read as a config,
/// so that the folder is not paired with another.
std::string mdpIdentityOfFile(const fs::path& config_path) {
  try {
    return deepbin::mdpIdentity(deepbin::loadRunConfig(config_path));
  } catch (const deepbin::ConfigError& e) {
    std::fprintf(stderr, "deepbin_compare: warning: %s: not paired with other folders (%s)\n",
                 config_path.string().c_str(), e.what());
    return "";
  }
}

/// One field of a CSV line as an integer or a finite double, the whole field consumed.
template <typename T>
bool parseField(const std::string& field, T& value) {
  const char* end = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(field.data(), end, value);
  if (ec != std::errc() || ptr != end) return false;
  if constexpr (std::is_floating_point_v<T>) return std::isfinite(value);
  return true;
}

/// episode_workers.csv (row,worker_id,episode_id,steps,return) -> (worker, episode) -> return.
/// Its rows are the same episodes in the same order as episodes.csv (`returns`): checked, so
/// the paired test never uses other numbers than the table. For episodes.csv files without
/// the seed and worker_id columns (or with them empty).
std::map<std::pair<int, std::int64_t>, double> readWorkerEpisodes(const fs::path& csv_path,
                                                                  const std::vector<double>& returns) {
  std::istringstream csv(readText(csv_path));
  std::string line;
  if (!std::getline(csv, line) || line != "row,worker_id,episode_id,steps,return") {
    throw std::runtime_error(fmt::format("'{}': header '{}' is not 'row,worker_id,episode_id,steps,return'",
                                         csv_path.string(), line));
  }
  std::map<std::pair<int, std::int64_t>, double> out;
  std::size_t rows = 0;
  for (int line_number = 2; std::getline(csv, line); ++line_number) {
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
    std::int64_t row = 0, episode = 0;
    int worker = 0, steps = 0;
    double value = 0.0;
    if (cells.size() != 5 || line.back() == ',' || !parseField(cells[0], row) || !parseField(cells[1], worker) ||
        !parseField(cells[2], episode) || !parseField(cells[3], steps) || !parseField(cells[4], value)) {
      throw std::runtime_error(fmt::format("'{}' line {}: '{}' is not row,worker_id,episode_id,steps,return",
                                           csv_path.string(), line_number, line));
    }
    if (rows >= returns.size() || std::abs(value - returns[rows]) > 1e-9 * std::max(1.0, std::abs(value))) {
      throw std::runtime_error(fmt::format("'{}' line {}: return {} differs from episodes.csv's episode {} ({})",
                                           csv_path.string(), line_number, value, rows + 1,
                                           rows < returns.size() ? fmt::format("{}", returns[rows]) : "none"));
    }
    ++rows;
    if (!out.emplace(std::make_pair(worker, episode), value).second) {
      throw std::runtime_error(fmt::format("'{}' line {}: worker {} episode {} appears twice", csv_path.string(),
                                           line_number, worker, episode));
    }
  }
  if (rows != returns.size()) {
    throw std::runtime_error(fmt::format("'{}': {} episodes, episodes.csv has {}", csv_path.string(), rows, returns.size()));
  }
  return out;
}

/// The piles of episodes.csv's rows from its own key columns: the run's seed and (worker,
/// episode) -> discounted return. None when the header lacks seed or worker_id or a row leaves
/// one empty (files from before these columns, or from a writer that did not know them).
struct PileKeys {
  std::uint64_t seed = 0;
  std::map<std::pair<int, std::int64_t>, double> by_episode;
};
std::optional<PileKeys> readPileKeys(const fs::path& csv_path) {
  std::istringstream csv(readText(csv_path));
  std::string line;
  std::getline(csv, line);
  const auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::size_t start = 0;
    for (std::size_t comma; (comma = text.find(',', start)) != std::string::npos; start = comma + 1) {
      cells.push_back(text.substr(start, comma - start));
    }
    cells.push_back(text.substr(start));
    return cells;
  };
  const std::vector<std::string> header = split(line);
  const auto indexOf = [&](const char* name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const std::size_t seed_at = indexOf("seed"), worker_at = indexOf("worker_id"), episode_at = indexOf("episode_id"),
                    return_at = indexOf("discounted_return");
  if (std::max({seed_at, worker_at, episode_at, return_at}) >= header.size()) return std::nullopt;
  PileKeys keys;
  std::optional<std::uint64_t> seed;
  for (int line_number = 2; std::getline(csv, line); ++line_number) {
    if (line.empty()) continue;
    const std::vector<std::string> cells = split(line);
    if (cells.size() != header.size() || cells[seed_at].empty() || cells[worker_at].empty()) return std::nullopt;
    std::uint64_t row_seed = 0;
    int worker = 0;
    std::int64_t episode = 0;
    double value = 0.0;
    if (!parseField(cells[seed_at], row_seed) || !parseField(cells[worker_at], worker) ||
        !parseField(cells[episode_at], episode) || !parseField(cells[return_at], value)) {
      throw std::runtime_error(fmt::format("'{}' line {}: seed '{}', worker_id '{}', episode_id '{}' or "
                                           "discounted_return '{}' is not a number",
                                           csv_path.string(), line_number, cells[seed_at], cells[worker_at],
                                           cells[episode_at], cells[return_at]));
    }
    if (seed && *seed != row_seed) {
      throw std::runtime_error(fmt::format("'{}' line {}: seed {} differs from the seed {} of the rows before",
                                           csv_path.string(), line_number, row_seed, *seed));
    }
    seed = row_seed;
    if (!keys.by_episode.emplace(std::make_pair(worker, episode), value).second) {
      throw std::runtime_error(fmt::format("'{}' line {}: worker {} episode {} appears twice", csv_path.string(),
                                           line_number, worker, episode));
    }
  }
  if (!seed) return std::nullopt;
  keys.seed = *seed;
  return keys;
}

Evaluation loadEvaluation(const fs::path& dir) {
  Evaluation e;
  e.dir = dir;
  const fs::path summary_path = dir / "summary.json";
  nlohmann::json summary;
  try {
    summary = nlohmann::json::parse(readText(summary_path));
  } catch (const nlohmann::json::exception& ex) {
    throw std::runtime_error(fmt::format("'{}': not valid JSON: {}", summary_path.string(), ex.what()));
  }
  if (!summary.contains("policy") || !summary["policy"].is_string()) {
    throw std::runtime_error(fmt::format("'{}': no string field 'policy'", summary_path.string()));
  }
  e.policy = summary["policy"].get<std::string>();
  e.label = e.policy;
  if (summary.contains("wall_s") && summary["wall_s"].is_number()) e.wall_s = summary["wall_s"].get<double>();
  const std::map<std::string, std::vector<double>> columns = readEpisodeColumns(dir / "episodes.csv");
  e.returns = columns.at("discounted_return");
  if (columns.count("clearance") && !e.returns.empty()) e.clearing = clearingMetrics(columns);
  const bool has_seed = summary.contains("seed") && summary["seed"].is_number_integer();
  const bool has_piles = summary.contains("catalog_hash") && summary["catalog_hash"].is_string() &&
                         fs::is_regular_file(dir / "config.toml");
  std::optional<PileKeys> keys = readPileKeys(dir / "episodes.csv");
  if (keys && has_seed && summary["seed"].is_number_unsigned() && summary["seed"].get<std::uint64_t>() != keys->seed) {
    throw std::runtime_error(fmt::format("'{}': seed {} differs from the seed {} of episodes.csv", summary_path.string(),
                                         summary["seed"].get<std::uint64_t>(), keys->seed));
  }
  const std::string mdp = has_piles ? mdpIdentityOfFile(dir / "config.toml") : std::string();
  if (keys && !mdp.empty()) {
    e.by_episode = std::move(keys->by_episode);
    e.pile_identity = fmt::format("seed {} catalog {}\n{}", keys->seed, summary["catalog_hash"].get<std::string>(), mdp);
  } else if (has_seed && !mdp.empty() && fs::is_regular_file(dir / "episode_workers.csv")) {
    e.by_episode = readWorkerEpisodes(dir / "episode_workers.csv", e.returns);
    e.pile_identity = fmt::format("seed {} catalog {}\n{}", summary["seed"].get<std::int64_t>(),
                                  summary["catalog_hash"].get<std::string>(), mdp);
  }
  if (e.returns.size() < 2) {
    throw std::runtime_error(fmt::format("'{}': {} episodes, a comparison needs >= 2", (dir / "episodes.csv").string(),
                                         e.returns.size()));
  }
  const double n = static_cast<double>(e.returns.size());
  for (double r : e.returns) e.mean += r;
  e.mean /= n;
  double ss = 0.0;
  for (double r : e.returns) ss += (r - e.mean) * (r - e.mean);
  e.sd = std::sqrt(ss / (n - 1.0));
  e.ci95 = deepbin::studentTQuantile(0.975, n - 1.0) * e.sd / std::sqrt(n);
  // The two files of one evaluation must agree.
  if (summary.contains("mean_return") && summary["mean_return"].is_number()) {
    const double m = summary["mean_return"].get<double>();
    if (std::abs(m - e.mean) > 1e-6 * std::max(1.0, std::abs(m))) {
      throw std::runtime_error(fmt::format("'{}': mean_return {} differs from the mean {} of episodes.csv",
                                           summary_path.string(), m, e.mean));
    }
  }
  if (e.clearing) {
    const auto agree = [&](const char* key, double from_csv) {
      if (!summary.contains(key) || !summary[key].is_number()) return;  // (null: NaN, e.g. no robot time)
      const double v = summary[key].get<double>();
      if (std::abs(v - from_csv) > 1e-6 * std::max(1.0, std::abs(v))) {
        throw std::runtime_error(fmt::format("'{}': {} {} differs from the {} of episodes.csv", summary_path.string(),
                                             key, v, from_csv));
      }
    };
    agree("mean_clearance", e.clearing->mean_clearance);
    agree("grasp_success_rate", e.clearing->grasp_success_rate);
    agree("action_efficiency", e.clearing->action_efficiency);
    agree("pushes_per_episode", e.clearing->pushes_per_episode);
    agree("fell_out_per_episode", e.clearing->fell_out_per_episode);
    agree("picks_per_hour", e.clearing->picks_per_hour);
  }
  return e;
}

struct PairTest {
  std::size_t a = 0, b = 0;  // indices into the sorted evaluations, mean a >= mean b
  deepbin::WelchTTest test;
  bool defined = true;       // false when both samples have zero spread
  std::optional<deepbin::PairedTTest> paired;  // when both ran the same piles (>= 2 shared, spread > 0)
};

/// The paired test over the episodes both evaluations ran on the same piles, if they did.
std::optional<deepbin::PairedTTest> pairedTest(const Evaluation& ea, const Evaluation& eb) {
  if (ea.pile_identity.empty() || ea.pile_identity != eb.pile_identity) return std::nullopt;
  std::vector<double> a, b;
  for (const auto& [key, value] : ea.by_episode) {
    const auto other = eb.by_episode.find(key);
    if (other == eb.by_episode.end()) continue;
    a.push_back(value);
    b.push_back(other->second);
  }
  try {
    return deepbin::pairedTTest(a, b);
  } catch (const std::invalid_argument&) {
    return std::nullopt;  // fewer than 2 shared episodes, or identical differences
  }
}

PairTest testPair(const std::vector<Evaluation>& evals, std::size_t a, std::size_t b) {
  PairTest p;
  p.a = a;
  p.b = b;
  const Evaluation& ea = evals[a];
  const Evaluation& eb = evals[b];
  if (ea.sd == 0.0 && eb.sd == 0.0) {
    p.paired = pairedTest(ea, eb);
    p.defined = false;
    p.test.p_greater = ea.mean > eb.mean ? 0.0 : (ea.mean == eb.mean ? 0.5 : 1.0);
    p.test.p_less = 1.0 - p.test.p_greater;
    p.test.p_two_sided = ea.mean == eb.mean ? 1.0 : 0.0;
    return p;
  }
  p.test = deepbin::welchTTest(ea.returns, eb.returns);
  p.paired = pairedTest(ea, eb);
  return p;
}

std::string fmtP(double p) {
  if (p < 1e-300) return "< 1e-300";
  if (p < 1e-3) return fmt::format("{:.1e}", p);
  return fmt::format("{:.3f}", p);
}

/// The paper's claim lowest < random <= greedy < greedy_highest < highest, checked pair by
/// pair: '<' needs a one-tailed Welch p < 0.05; '<=' holds unless the reverse is significant.
struct OrderCheck {
  std::string lower, higher, relation;
  double p_one_tailed = 1.0;   // H1: mean(higher) > mean(lower)
  double p_reverse = 1.0;      // H1: mean(lower) > mean(higher)
  std::optional<double> p_paired;  // the same H1, paired over shared piles (not the criterion)
  bool holds = false;
};

std::vector<OrderCheck> checkPaperOrdering(const std::vector<Evaluation>& evals) {
  const std::vector<deepbin::PaperOrderingStep>& chain = deepbin::paperOrdering();
  std::map<std::string, std::size_t> by_label;
  for (std::size_t i = 0; i < evals.size(); ++i) by_label[evals[i].label] = i;
  std::vector<OrderCheck> checks;
  for (std::size_t k = 0; k + 1 < chain.size(); ++k) {
    const auto lo = by_label.find(chain[k].policy);
    const auto hi = by_label.find(chain[k + 1].policy);
    if (lo == by_label.end() || hi == by_label.end()) continue;
    OrderCheck c;
    c.lower = chain[k].policy;
    c.higher = chain[k + 1].policy;
    c.relation = chain[k].relation_to_next;
    const PairTest t = testPair(evals, hi->second, lo->second);
    c.p_one_tailed = t.test.p_greater;
    c.p_reverse = t.test.p_less;
    if (t.paired) c.p_paired = t.paired->p_greater;
    c.holds = c.relation == "<" ? c.p_one_tailed < kSignificance : !(c.p_reverse < kSignificance);
    checks.push_back(c);
  }
  return checks;
}


struct CompareOptions {
  std::vector<std::string> dirs;
  std::string out_dir;
};

/// The command line into `options`; an exit code when the process must stop (--help, bad input).
std::optional<int> parseCommandLine(int argc, char** argv, CompareOptions& options) {
  CLI::App app{"deepbin_compare: Table-2-style comparison of evaluation folders with Welch t-tests"};
  app.add_option("dirs", options.dirs, "evaluation folders (each with summary.json and episodes.csv)")->required()->expected(1, -1);
  app.add_option("--out", options.out_dir, "where compare.md, compare.json, compare.dat, compare.gp go (default: the first folder's parent)");
  CLI11_PARSE(app, argc, argv);
  return std::nullopt;
}

/// The evaluations of `dirs`, repeated labels made unique with the folder name, best mean first.
std::vector<Evaluation> loadEvaluations(const std::vector<std::string>& dirs) {
  std::vector<Evaluation> evals;
  for (const std::string& d : dirs) evals.push_back(loadEvaluation(d));
  std::map<std::string, int> label_count;
  for (const Evaluation& e : evals) ++label_count[e.label];
  for (Evaluation& e : evals) {
    if (label_count[e.label] > 1) e.label += " (" + fs::absolute(e.dir).lexically_normal().filename().string() + ")";
  }
  std::stable_sort(evals.begin(), evals.end(), [](const Evaluation& a, const Evaluation& b) { return a.mean > b.mean; });
  return evals;
}

/// The table of evaluations (return, clearing metrics, paper value) into `md` and `j`.
void appendEvaluationTable(const std::vector<Evaluation>& evals, std::string& md, nlohmann::ordered_json& j) {
  md += "| policy | mean return (γ = 0.9) | ci95 | sd | n | episodes/s | clearance (± ci95) | grasp success | "
        "action efficiency | fell out/ep | pushes/ep | picks/h | paper (Table 2) |\n";
  md += "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Evaluation& e : evals) {
    const auto paper = kPaperTable2.find(e.policy);
    const std::string paper_text = paper != kPaperTable2.end() ? fmt::format("{}", paper->second)
                                   : e.policy == "dqn" ? "−2.0 (NN + φ_simple), −4.5 (linear)" : "";
    const double eps = e.wall_s > 0 ? e.returns.size() / e.wall_s : std::nan("");
    // "n/a" for a NaN (e.g. no grasp attempts), "–" for files without the clearing columns.
    const auto num = [](double v, int decimals) {
      return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : std::string("n/a");
    };
    std::string clearing_cells = "– | – | – | – | – | –";
    if (e.clearing) {
      const ClearingMetrics& c = *e.clearing;
      clearing_cells = fmt::format("{} ± {} | {} | {} | {} | {} | {}", num(c.mean_clearance, 3), num(c.ci95_clearance, 3),
                                   num(c.grasp_success_rate, 3), num(c.action_efficiency, 3),
                                   num(c.fell_out_per_episode, 2), num(c.pushes_per_episode, 2),
                                   num(c.picks_per_hour, 0));
    }
    md += fmt::format("| {} | {:.3f} | ±{:.3f} | {:.3f} | {} | {:.2f} | {} | {} |\n", e.label, e.mean, e.ci95, e.sd,
                      e.returns.size(), eps, clearing_cells, paper_text);
    nlohmann::ordered_json row;
    row["label"] = e.label;
    row["policy"] = e.policy;
    row["dir"] = e.dir.string();
    row["n"] = e.returns.size();
    row["mean_return"] = e.mean;
    row["ci95"] = e.ci95;
    row["sd_return"] = e.sd;
    row["episodes_per_s"] = eps;
    if (e.clearing) {  // (NaN is written as null)
      row["mean_clearance"] = e.clearing->mean_clearance;
      row["ci95_clearance"] = e.clearing->ci95_clearance;
      row["grasp_success_rate"] = e.clearing->grasp_success_rate;
      row["action_efficiency"] = e.clearing->action_efficiency;
      row["fell_out_per_episode"] = e.clearing->fell_out_per_episode;
      row["pushes_per_episode"] = e.clearing->pushes_per_episode;
      row["picks_per_hour"] = e.clearing->picks_per_hour;
    }
    if (paper != kPaperTable2.end()) row["paper"] = paper->second;
    j["evaluations"].push_back(row);
  }
}

/// The notes on the metrics and the table of Welch (and paired) t-tests of every pair into `md` and `j`.
void appendPairTable(const std::vector<Evaluation>& evals, std::string& md, nlohmann::ordered_json& j) {
  md += "\nClearance: items removed / items in the crate at reset, the mean over episodes with its Student-t\n"
        "95% interval. Grasp success: removals / grasp attempts; action efficiency: removals / actions\n"
        "(grasps and pushes); fell out: items that left the crate unintentionally; picks/h: 3600 × removals /\n"
        "simulated robot time (the [metrics] time model of the run config). Ratios are over all episodes.\n";
  md += "\nWelch's t-test (unequal variances) for every pair, A listed above B (mean A ≥ mean B);\n"
        "one-tailed p for H1: mean A > mean B, two-tailed for H1: mean A ≠ mean B. Where both ran\n"
        "the same piles (same seed, catalog and config), also the paired t-test over the episodes\n"
        "they share (matched by worker and episode): it removes what the pile itself contributes.\n\n"
        "| A | B | difference | t | dof | p one-tailed | p two-tailed | paired n | paired t | paired p one-tailed |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n";
  j["pairs"] = nlohmann::json::array();
  for (std::size_t a = 0; a < evals.size(); ++a) {
    for (std::size_t b = a + 1; b < evals.size(); ++b) {
      const PairTest p = testPair(evals, a, b);
      md += fmt::format("| {} | {} | {:.3f} | {} | {} | {} | {} | {} | {} | {} |\n", evals[a].label, evals[b].label,
                        evals[a].mean - evals[b].mean, p.defined ? fmt::format("{:.3f}", p.test.t) : "n/a",
                        p.defined ? fmt::format("{:.1f}", p.test.dof) : "n/a", fmtP(p.test.p_greater),
                        fmtP(p.test.p_two_sided), p.paired ? fmt::format("{}", p.paired->n) : "–",
                        p.paired ? fmt::format("{:.3f}", p.paired->t) : "–",
                        p.paired ? fmtP(p.paired->p_greater) : "–");
      nlohmann::ordered_json row;
      row["a"] = evals[a].label;
      row["b"] = evals[b].label;
      row["t"] = p.defined ? p.test.t : std::nan("");
      row["dof"] = p.defined ? p.test.dof : std::nan("");
      row["p_one_tailed"] = p.test.p_greater;
      row["p_two_tailed"] = p.test.p_two_sided;
      if (p.paired) {
        row["paired"] = {{"n", p.paired->n}, {"mean_difference", p.paired->mean_difference},
                         {"t", p.paired->t}, {"p_one_tailed", p.paired->p_greater},
                         {"p_two_tailed", p.paired->p_two_sided}};
      } else {
        row["paired"] = nullptr;
      }
      j["pairs"].push_back(row);
    }
  }
}

/// The check of the paper's baseline ordering (when any of its pairs is present) into `md` and `j`.
void appendOrderingCheck(const std::vector<Evaluation>& evals, std::string& md, nlohmann::ordered_json& j) {
  const std::vector<OrderCheck> checks = checkPaperOrdering(evals);
  j["paper_ordering"] = nlohmann::json::array();
  if (!checks.empty()) {
    bool all = true;
    md += "\nThe paper's ordering lowest < random ≤ greedy < greedy_highest < highest, pair by pair\n"
          "(`<`: one-tailed Welch p < 0.05; `≤`: the reverse is not significant; the paired p is\n"
          "shown beside, it is not the criterion):\n\n"
          "| pair | p (higher > lower) | p (lower > higher) | paired p (higher > lower) | holds |\n"
          "|---|---|---|---|---|\n";
    for (const OrderCheck& c : checks) {
      all = all && c.holds;
      md += fmt::format("| {} {} {} | {} | {} | {} | {} |\n", c.lower, c.relation == "<" ? "<" : "≤", c.higher,
                        fmtP(c.p_one_tailed), fmtP(c.p_reverse), c.p_paired ? fmtP(*c.p_paired) : "–",
                        c.holds ? "yes" : "**no**");
      nlohmann::ordered_json row;
      row["lower"] = c.lower;
      row["higher"] = c.higher;
      row["relation"] = c.relation;
      row["p_one_tailed"] = c.p_one_tailed;
      row["p_reverse"] = c.p_reverse;
      row["p_paired"] = c.p_paired ? nlohmann::json(*c.p_paired) : nlohmann::json(nullptr);
      row["holds"] = c.holds;
      j["paper_ordering"].push_back(row);
    }
    const bool complete = checks.size() == 4;
    md += fmt::format("\nOrdering {}{}.\n", all ? "holds" : "does not hold",
                      complete ? "" : " (for the pairs present; not all five baselines were given)");
    j["paper_ordering_holds"] = all && complete;
  }
}

/// The gnuplot bar chart: compare.dat and compare.gp in `out` (the script names absolute paths).
void writeChart(const std::vector<Evaluation>& evals, const fs::path& out, const fs::path& out_abs) {
  // Bar chart like seed Figure 6: our mean with its 95% interval beside the paper's value.
  std::string dat = "# label mean ci95 paper (? = none)\n";
  for (const Evaluation& e : evals) {
    const auto paper = kPaperTable2.find(e.policy);
    std::string label = e.label;
    std::replace(label.begin(), label.end(), '_', '-');  // gnuplot would read _ as subscript
    dat += fmt::format("\"{}\" {} {} {}\n", label, e.mean, e.ci95,
                       paper != kPaperTable2.end() ? fmt::format("{}", paper->second) : "?");
  }
  deepbin::writeFileAtomically(out / "compare.dat", dat);
  const std::string gp =
      "# Bar chart of mean discounted return per policy (ours with 95% CI; paper Table 2).\n"
      "set terminal pngcairo size 900,520 font ',11'\n"
      "set output '" + (out_abs / "compare.png").string() + "'\n"
      "set datafile missing '?'\n"
      "set style data histogram\n"
      "set style histogram errorbars gap 2 lw 1.5\n"
      "set style fill solid 0.8 border -1\n"
      "set boxwidth 0.9\n"
      "set ylabel 'mean discounted return per episode (γ = 0.9)'\n"
      "set title 'Policies on the built-in catalog (error bars: 95% CI)'\n"
      "set grid ytics\n"
      "set xzeroaxis lt -1\n"
      "set key top left\n"
      "plot '" + (out_abs / "compare.dat").string() + "' using 2:3:xtic(1) title 'deepbin' lc rgb '#4477aa', \\\n"
      "     '' using 4:(0) title 'paper (Table 2)' lc rgb '#cccccc'\n";
  deepbin::writeFileAtomically(out / "compare.gp", gp);
}

/// Loads the evaluations, writes compare.md, compare.json and the chart, prints the report.
void runComparison(const CompareOptions& options) {
  const std::vector<Evaluation> evals = loadEvaluations(options.dirs);
  const fs::path out = options.out_dir.empty() ? fs::absolute(options.dirs.front()).lexically_normal().parent_path()
                                               : fs::path(options.out_dir);
  fs::create_directories(out);
  const fs::path out_abs = fs::absolute(out);  // the gnuplot script works from any folder

  std::string md;
  nlohmann::ordered_json j;
  j["significance"] = kSignificance;
  appendEvaluationTable(evals, md, j);
  appendPairTable(evals, md, j);
  appendOrderingCheck(evals, md, j);
  deepbin::writeFileAtomically(out / "compare.md", md);
  deepbin::writeFileAtomically(out / "compare.json", j.dump(2) + "\n");
  writeChart(evals, out, out_abs);
  std::fputs(md.c_str(), stdout);
  std::printf("\nwrote %s, %s, %s\n", (out / "compare.md").c_str(), (out / "compare.json").c_str(),
              (out / "compare.gp").c_str());
}

}  // namespace

int main(int argc, char** argv) {
  CompareOptions options;
  if (const std::optional<int> exit_code = parseCommandLine(argc, argv, options)) return *exit_code;
  try {
    runComparison(options);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "deepbin_compare: %s\n", e.what());
    return 1;
  }
}
