// The main job's report: see run_report.hpp.
#include "launcher/run_report.hpp"

#include "files/atomic_file.hpp"
#include "launcher/commands.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace deepbin::launcher {
namespace {

namespace fs = std::filesystem;

std::optional<nlohmann::json> readJsonIfAny(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return std::nullopt;
  return j;
}

/// A number with `decimals`, or "n/a" (null, missing, not a number).
std::string number(const nlohmann::json& j, const char* key, int decimals) {
  if (!j.contains(key) || !j.at(key).is_number()) return "n/a";
  return fmt::format("{:.{}f}", j.at(key).get<double>(), decimals);
}

std::string integer(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || !j.at(key).is_number()) return "n/a";
  return fmt::format("{}", j.at(key).get<std::int64_t>());
}

/// Files in `dir` whose names end with `suffix`, sorted (what `ls dir/*suffix` lists).
std::vector<fs::path> filesEnding(const fs::path& dir, const std::string& suffix) {
  std::vector<fs::path> found;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(dir, error)) {
    const std::string name = entry.path().filename().string();
    if (name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      found.push_back(entry.path());
    }
  }
  std::sort(found.begin(), found.end());
  return found;
}

/// The cycle times behind picks/h from a summary's robot_time_model; empty when absent.
std::string robotTimeCycles(const nlohmann::json& summary) {
  if (!summary.contains("robot_time_model") || !summary.at("robot_time_model").is_object()) return "";
  const nlohmann::json& m = summary.at("robot_time_model");
  double v[8];
  const char* keys[8] = {"sense_plan_s", "approach_s", "close_s", "lift_s", "place_s", "return_s", "push_s", "retreat_s"};
  for (int i = 0; i < 8; ++i) {
    if (!m.contains(keys[i]) || !m.at(keys[i]).is_number()) return "";
    v[i] = m.at(keys[i]).get<double>();
  }
  return fmt::format("successful grasp {:g} s (sense/plan {:g} + approach {:g} + close {:g} + lift {:g} + place {:g} + "
                     "return {:g}), failed grasp {:g} s (no place, no return), push {:g} s (sense/plan + approach + "
                     "push {:g} + retreat {:g})",
                     v[0] + v[1] + v[2] + v[3] + v[4] + v[5], v[0], v[1], v[2], v[3], v[4], v[5], v[0] + v[1] + v[2] + v[3],
                     v[0] + v[1] + v[6] + v[7], v[6], v[7]);
}

/// "grasp database: ..." as the first evaluation's planner logged it (for the report).
std::string graspdbLogLine(const fs::path& run_dir) {
  std::vector<fs::path> logs;
  for (const auto& entry : fs::directory_iterator(run_dir)) {
    if (fs::exists(entry.path() / "planner.log")) logs.push_back(entry.path() / "planner.log");
  }
  std::sort(logs.begin(), logs.end());
  for (const fs::path& log_file : logs) {
    std::ifstream in(log_file);
    std::string line;
    while (std::getline(in, line)) {
      const std::size_t at = line.find("grasp database: ");
      if (at != std::string::npos) return line.substr(at);
    }
  }
  return "";
}

std::string gitShortHead(const LaunchContext& context) {
  const std::string out = (fs::temp_directory_path() / fmt::format("deepbin_git_{}.txt", ::getpid())).string();
  std::string head = "unknown";
  try {
    if (runToEnd(context, "git", {"/usr/bin/git", "-C", context.root.string(), "rev-parse", "--short", "HEAD"}, "/dev/null",
                 out).success()) {
      std::string text = readText(out);
      while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
      if (!text.empty()) head = text;
    }
  } catch (const std::runtime_error&) {
  }
  fs::remove(out);
  return head;
}

std::string pValue(double p) {
  if (std::isnan(p)) return "n/a";
  return p < 0.001 ? fmt::format("{:.1e}", p) : fmt::format("{:.3f}", p);
}

/// A training's paragraph of the report.
void trainingParagraph(std::ostringstream& r, const Training& t) {
  const std::optional<nlohmann::json> summary = readJsonIfAny(t.dir / "train_summary.json");
  const std::string folder = t.dir.filename().string();
  if (!t.ok || !summary) {
    r << "Training " << t.name << " (seed " << t.seed << ") failed ("
      << (t.ok ? "no readable " + folder + "/train_summary.json" : t.status) << "); see `" << folder << ".out` and `"
      << folder << "/agent.log`.\n\n";
    return;
  }
  std::string last;
  {
    std::ifstream curve(t.dir / "curve.csv");
    for (std::string line; std::getline(curve, line);) {
      if (!line.empty()) last = line;
    }
  }
  r << "`" << t.name << "`, training seed " << t.seed << " (piles different from the evaluation's): "
    << integer(*summary, "episodes") << " episodes in " << number(*summary, "wall_s", 0) << " s (the run waited "
    << t.wait_s << " s for it).\nLast curve row (episode, step, return, running average, ε, loss): `" << last << "`.\n";
  if (fs::exists(t.dir / "curve.png")) r << "\n![learning curve of " << t.name << "](" << folder << "/curve.png)\n";
  r << "\n";
}

}  // namespace

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Superiority superiority(const nlohmann::json& compare, const std::string& a, const std::string& b) {
  Superiority s;
  if (!compare.contains("pairs") || !compare.at("pairs").is_array()) return s;
  for (const nlohmann::json& pair : compare.at("pairs")) {
    if (!pair.contains("a") || !pair.contains("b") || !pair.contains("p_one_tailed")) continue;
    const bool forward = pair.at("a") == a && pair.at("b") == b, reverse = pair.at("a") == b && pair.at("b") == a;
    if ((!forward && !reverse) || !pair.at("p_one_tailed").is_number()) continue;
    const double welch = pair.at("p_one_tailed").get<double>();
    s.welch = forward ? welch : 1.0 - welch;
    s.paired = std::nan("");  // no paired test (other piles)
    if (pair.contains("paired") && pair.at("paired").is_object() && pair.at("paired").contains("p_one_tailed") &&
        pair.at("paired").at("p_one_tailed").is_number()) {
      const double paired = pair.at("paired").at("p_one_tailed").get<double>();
      s.paired = forward ? paired : 1.0 - paired;
    }
    s.found = true;
    return s;
  }
  return s;
}

/// The criterion for each trained network: above greedy_highest and the best other non-oracle
/// baseline (greedy or random, by mean) at one-tailed p below compare.json's significance (0.05)
/// by Welch's and by the paired test. Empty when compare.json or a baseline is missing.
std::string criterionSection(const fs::path& run_dir, const std::vector<Training>& trainings) {
  const std::optional<nlohmann::json> compare = readJsonIfAny(run_dir / "compare.json");
  if (!compare || !compare->contains("evaluations") || !compare->at("evaluations").is_array()) return "";
  std::map<std::string, std::pair<std::string, double>> by_dir;  // folder name → (label, mean)
  for (const nlohmann::json& e : compare->at("evaluations")) {
    if (!e.contains("dir") || !e.contains("label") || !e.contains("mean_return") || !e.at("mean_return").is_number()) continue;
    by_dir[fs::path(e.at("dir").get<std::string>()).filename().string()] = {e.at("label").get<std::string>(),
                                                                           e.at("mean_return").get<double>()};
  }
  if (!by_dir.count("greedy_highest") || !by_dir.count("greedy") || !by_dir.count("random")) return "";
  const std::string other = by_dir.at("greedy").second >= by_dir.at("random").second ? "greedy" : "random";
  const double alpha = compare->contains("significance") && compare->at("significance").is_number()
                           ? compare->at("significance").get<double>()
                           : 0.05;
  std::ostringstream r;
  r << "## The learned policy against the rules\n\n"
    << "The criterion: above greedy_highest and the best other baseline that plans its grasps\n(" << other
    << " here; lowest and highest are oracles that remove an item without a grasp), at one-tailed\n"
    << fmt::format("p < {:g} by Welch's test and by the paired test over the same piles.\n\n", alpha)
    << "| network | training seed | mean return | > greedy_highest: Welch / paired | > "
    << other << ": Welch / paired | meets |\n|---|---|---|---|---|---|\n";
  int evaluated = 0, met = 0;
  for (const Training& t : trainings) {
    if (!by_dir.count(t.name)) {
      r << "| " << t.name << " | " << t.seed << " | (no evaluation: " << t.status << ") | | | no |\n";
      continue;
    }
    const auto& [label, mean] = by_dir.at(t.name);
    const Superiority g = superiority(*compare, label, by_dir.at("greedy_highest").first);
    const Superiority o = superiority(*compare, label, by_dir.at(other).first);
    const auto passes = [&](const Superiority& p) { return p.found && p.welch < alpha && p.paired < alpha; };
    const bool meets = passes(g) && passes(o);
    ++evaluated;
    met += meets ? 1 : 0;
    const auto shown = [](const Superiority& p) {
      return p.found ? pValue(p.welch) + " / " + pValue(p.paired) : std::string("n/a (no such pair)");
    };
    r << fmt::format("| {} | {} | {:.3f} | {} | {} | {} |\n", label, t.seed, mean, shown(g), shown(o),
                     meets ? "**yes**" : "no");
  }
  if (trainings.size() == 1) {
    r << "\nThe training " << (met == 1 ? "meets" : "does not meet") << " it";
  } else {
    r << "\n" << met << " of " << trainings.size() << " trainings meet it";
    if (evaluated < static_cast<int>(trainings.size())) r << " (" << evaluated << " evaluated)";
  }
  r << ". The claim needs at least 2 of 3 training seeds: `./deepbin run --trainings 3`\n"
       "(about 25 minutes here) tests it for this run's training (the results page's protocol was the\n"
       "same with `[learner] double_dqn = true`, evaluated in-process). One training's result varies\n"
       "(2 workers: not bit-reproducible), and the learned policy's edge over greedy_highest (about\n"
       "+0.24 in ten trainings) is close to what Welch's test can show at 500 episodes:\n"
       "docs/results/2026-12-17-bin-clearing.md.\n\n";
  return r.str();
}

void writeReport(const LaunchContext& context, const ReportInput& in) {
  const fs::path& dir = in.run_dir;
  std::ostringstream r;
  r << "# deepbin run " << dir.filename().string() << "\n\n";
  r << "Built-in catalog, git " << gitShortHead(context) << ", " << availableCores() << " cores,\n";
  r << "finished in " << in.total_s << " s. Grasp database: " << in.graspdb_state << "\n";
  r << "(" << graspdbLogLine(dir) << ").\n";
  r << "Run config: [config.toml](config.toml) (" << (in.config.empty() ? "every default" : "from " + in.config) << ").\n";
  r << "The default action space: grasps approached straight down or tilted up to 30 deg, and pushes;\n"
       "the gripper (fingers, palm, wrist stub) is checked against every other item and the crate along\n"
       "its whole approach. The seed's top-down MDP is configs/seed_honest.toml, the seed's own code\n"
       "configs/seed_code.toml (docs/bin_clearing.md, docs/seed_code.md).\n\n";
  r << "## Policies\n\n";
  const long weak = std::min(std::stol(in.episodes), in.weak_baseline_episodes);
  r << in.episodes << " episodes per policy"
    << (weak < std::stol(in.episodes) ? fmt::format(" (lowest and random, far below the others: {})", weak) : "")
    << ", evaluation seed " << in.seed << "\n(the same piles for every policy). Return =\n"
    << "discounted (γ = 0.9) total reward per episode; ci95 = Student-t 95% interval of the mean. The\n"
       "paper's values are its average total reward over 500 episodes (Table 2). Welch's test and the\n"
       "paired test (same piles, matched by worker and episode) are both shown; the learned policy's\n"
       "criterion below needs both.\n\n";
  r << "Clearing the bin (VPG's and Dex-Net 4.0's metrics, beside the return): clearance = items removed /\n"
       "items in the crate at reset (mean ± ci95 over episodes); grasp success = removals / grasp attempts;\n"
       "action efficiency = removals / actions (grasps and pushes); fell out and pushes per episode; picks/h =\n"
       "3600 × removals / simulated robot time (all ratios over all episodes of a policy), from the\n";
  std::string cycles;
  std::vector<fs::path> summaries;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (fs::exists(entry.path() / "summary.json")) summaries.push_back(entry.path() / "summary.json");
  }
  std::sort(summaries.begin(), summaries.end());
  if (!summaries.empty()) {
    if (const auto first = readJsonIfAny(summaries.front())) cycles = robotTimeCycles(*first);
  }
  r << (cycles.empty() ? "[metrics] time model of config.toml.\n" : "[metrics] time model of config.toml: " + cycles + ".\n");
  r << "\n" << readText(dir / "compare.md") << "\n";
  if (fs::exists(dir / "compare.png")) r << "![mean return per policy](compare.png)\n\n";
  std::string times;
  for (const std::string& t : in.times) times += (times.empty() ? "" : " ") + t;
  r << "Wall time per evaluation [s]: " << times << ".\n\n";
  r << criterionSection(dir, in.trainings);
  r << "## Training (DQN, φ_local, an ensemble of " << in.ensemble << " MLPs 200-10)\n\n";
  r << in.train_steps << " environment steps per training (ε 1 → 0.1 over the first 3/4, learning rate 0.0025 →\n"
    << "0.00005; Table 1 otherwise; squared TD error; " << in.ensemble << " networks, each with its own initialisation,\n"
    << "target network and batches from the one replay, acting on their mean q); the trainings ran one\n"
    << "after another, the first beside the baselines, each next one beside the last one's evaluation.\n"
    << "Each `dqn` row above is the final network of its training, greedy.\n\n";
  for (const Training& t : in.trainings) trainingParagraph(r, t);
  r << "The protocol behind the learned policy's claim (seeds 2-4, `./deepbin train --features local\n"
    << "--model mlp --steps 30000 --seed S --ensemble 5 --epsilon-decay-steps 22500 --lr-decay-steps\n"
    << "30000`, Double DQN, in-process evaluation on the same 500 piles) and the other seeds and\n"
    << "catalog: docs/results/2026-12-17-bin-clearing.md.\n";
  r << "\n## Grasp database and snapshots\n\n";
  if (const auto graspdb = readJsonIfAny(dir / "graspdb" / "summary.json")) {
    r << integer(*graspdb, "grasps") << " grasps on " << integer(*graspdb, "items") << " items,\n"
      << "FC90 = " << number(*graspdb, "fc90", 4) << ", fraction of antipodal candidates with FC > 0.001:\n"
      << number(*graspdb, "fraction_fc_above_0_001", 3) << ".\n\n";
  }
  const std::vector<fs::path> histograms = filesEnding(dir / "graspdb", "_histogram.png");
  if (!histograms.empty()) r << "![grasp quality and p_g](graspdb/" << histograms.front().filename().string() << ")\n\n";
  const fs::path snapshots = dir / "greedy_highest" / "snapshots";
  if (fs::exists(snapshots / "index.md")) {
    r << "Snapshots of the first greedy_highest episode, rendered live while it ran (before/after each\n"
         "removal, contact sheet, animation): [greedy_highest/snapshots/index.md](greedy_highest/snapshots/index.md);\n"
         "the same episode replayed from its log: [greedy_highest/replay_snapshots/index.md](greedy_highest/replay_snapshots/index.md).\n";
    if (const auto render = readJsonIfAny(snapshots / "render_summary.json")) {
      r << integer(*render, "removals_rendered") << " removals rendered live, " << integer(*render, "removals_dropped")
        << " dropped.\n";
    }
    const std::vector<fs::path> sheets = filesEnding(snapshots, "_sheet.png");
    if (!sheets.empty()) {
      r << "\n![episode contact sheet](greedy_highest/snapshots/" << sheets.front().filename().string() << ")\n";
    }
    r << "\n";
  }
  r << "Per-episode rows: `<policy>/episodes.csv`; LCM traffic: `<policy>/run.lcmlog`; statistics:\n"
       "`compare.json`.\n";
  try {
    writeFileAtomically(dir / "report.md", r.str());
  } catch (const FileError& e) {
    throw LaunchError(e.what());
  }
}

}  // namespace deepbin::launcher
