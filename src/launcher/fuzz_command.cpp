// `deepbin fuzz [--seconds S] [TARGET]`: runs the libFuzzer targets that the script built into
// the fuzz build (clang, ASan+UBSan: build-fuzz/fuzz/fuzz_<target>) one after the other, each
// supervised for S seconds on a scratch corpus plus the seeds of fuzz/corpus/<target>/, with
// progress and time left; the crash, leak and timeout inputs a run leaves are copied into
// fuzz/corpus/<target>/regressions/ (replayed by ctest, test_fuzz_regressions). Prints one
// JSON object: per target the runs, coverage, exit and new inputs; exit status 1 on a finding.
#include "launcher/commands.hpp"

#include "launcher/progress_meter.hpp"
#include "files/tool_paths.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>

namespace deepbin::launcher {
namespace {

namespace fs = std::filesystem;
namespace sv = deepbin::supervisor;
using Json = nlohmann::ordered_json;

/// Extra seconds a fuzzer gets past -max_total_time (its final merge and stats) before it is
/// stopped as hung.
constexpr double kOverrunS = 120.0;

std::string joined(const std::vector<std::string>& words) {
  std::string out;
  for (const std::string& w : words) out += (out.empty() ? "" : " ") + w;
  return out;
}

/// The regular files directly in `dir` (names, sorted); none when it does not exist.
std::vector<std::string> filesIn(const fs::path& dir) {
  std::vector<std::string> names;
  std::error_code error;
  if (!fs::is_directory(dir, error)) return names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file()) names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

/// What a libFuzzer log says: executed inputs, coverage, the first error line.
struct FuzzerLog {
  std::optional<std::int64_t> runs;  // stat::number_of_executed_units (-print_final_stats)
  std::optional<std::int64_t> cov;   // the last "cov: N"
  std::string first_error;           // the first line with ERROR or "runtime error" (100 characters)
};

FuzzerLog readFuzzerLog(const fs::path& log_file) {
  static const std::regex cov_pattern(R"(cov: ([0-9]+))");
  static const std::string runs_key = "stat::number_of_executed_units:";
  FuzzerLog out;
  std::ifstream in(log_file);
  std::smatch m;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(runs_key, 0) == 0) out.runs = std::strtoll(line.c_str() + runs_key.size(), nullptr, 10);
    if (std::regex_search(line, m, cov_pattern)) out.cov = std::stoll(m[1]);
    if (out.first_error.empty() && (line.find("ERROR") != std::string::npos || line.find("runtime error") != std::string::npos)) {
      out.first_error = line.substr(0, 100);
    }
  }
  return out;
}

Json orNull(const std::optional<std::int64_t>& v) { return v ? Json(*v) : Json(nullptr); }

/// Copies each file of `from` into `to` (a name already there gets a numbered suffix);
/// the paths written.
std::vector<std::string> copyNewInputs(const fs::path& from, const fs::path& to) {
  std::vector<std::string> copied;
  for (const std::string& name : filesIn(from)) {
    fs::path target = to / name;
    for (int k = 1; fs::exists(target); ++k) target = to / fmt::format("{}.{}", name, k);
    fs::copy_file(from / name, target);
    copied.push_back(target.string());
  }
  return copied;
}

}  // namespace

std::vector<std::string> fuzzTargets() {
  std::istringstream words(DEEPBIN_FUZZ_TARGETS);
  std::vector<std::string> out;
  for (std::string w; words >> w;) out.push_back(w);
  return out;
}

int runFuzz(const LaunchContext& context, const FuzzOptions& o) {
  const std::vector<std::string> known = fuzzTargets();
  if (!std::regex_match(o.seconds, std::regex("[1-9][0-9]*"))) {
    throw LaunchError("fuzz: --seconds needs a whole number of seconds (at least 1), got '" + o.seconds + "'");
  }
  std::vector<std::string> targets = known;
  if (!o.target.empty()) {
    if (std::find(known.begin(), known.end(), o.target) == known.end()) {
      throw LaunchError("fuzz: unknown target '" + o.target + "' (targets: " + joined(known) + ")");
    }
    targets = {o.target};
  }
  if (o.check_only) return 0;
  const fs::path build = fs::absolute(o.fuzz_build.empty() ? context.root / "build-fuzz" : fs::path(o.fuzz_build));
  const fs::path corpus = fs::absolute(o.corpus.empty() ? context.root / "fuzz" / "corpus" : fs::path(o.corpus));
  for (const std::string& t : targets) {
    if (::access((build / "fuzz" / ("fuzz_" + t)).c_str(), X_OK) != 0) {
      throw LaunchError(fmt::format("fuzz: {} is not built (./deepbin fuzz builds it)", (build / "fuzz" / ("fuzz_" + t)).string()));
    }
  }
  const std::string nice = resolveDebianTool("nice", "coreutils");
  const double seconds = std::stod(o.seconds);
  const double total_s = seconds * static_cast<double>(targets.size());
  ProgressMeter meter("fuzz", ::isatty(STDERR_FILENO) == 1);
  Json results = Json::array();
  int findings = 0;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const std::string& t = targets[i];
    const fs::path seeds = corpus / t, work = build / "corpus" / t, artifacts = build / "artifacts" / t;
    const fs::path log_file = build / ("fuzz_" + t + ".log");
    fs::create_directories(seeds / "regressions");
    fs::create_directories(work);
    fs::remove_all(artifacts);
    fs::create_directories(artifacts);
    const std::vector<std::string> present = filesIn(seeds);
    if (std::none_of(present.begin(), present.end(), [](const std::string& n) { return n.rfind("seed_", 0) == 0; })) {
      const sv::ExitStatus made = runToEnd(context, "fuzz_make_seed_corpus",
                                           {(build / "fuzz" / "fuzz_make_seed_corpus").string(), corpus.string()},
                                           (build / "fuzz_make_seed_corpus.log").string());
      if (!made.success()) throw LaunchError("fuzz: fuzz_make_seed_corpus exited with " + made.describe());
    }
    log(fmt::format("fuzz {}: {} s (log: {})", t, o.seconds, log_file.string()));
    sv::Supervisor supervisor(context.supervisorOptions());
    sv::ChildSpec spec;
    spec.name = "fuzz_" + t;
    spec.argv = {nice, "-n", "10", (build / "fuzz" / ("fuzz_" + t)).string(), work.string(), seeds.string(),
                 "-max_total_time=" + o.seconds, "-timeout=10", "-rss_limit_mb=2048", "-max_len=8192",
                 "-artifact_prefix=" + artifacts.string() + "/", "-print_final_stats=1"};
    spec.log_path = log_file.string();
    spec.service = false;
    const sv::Supervisor::Id id = supervisor.start(spec);
    const auto started = std::chrono::steady_clock::now();
    bool overran = false;
    sv::ExitStatus status = supervisor.waitExit(id, [&] {
      const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      const double done_s = seconds * static_cast<double>(i) + std::min(elapsed_s, seconds);
      meter.show(done_s / total_s, fmt::format("{} ({}/{}): {:.0f}/{} s, {} left", t, i + 1, targets.size(),
                                               std::min(elapsed_s, seconds), o.seconds, clockText(total_s - done_s)));
      if (elapsed_s > seconds + kOverrunS && !overran) {
        overran = true;
        supervisor.sendSignal(id, SIGKILL);
      }
    });
    const std::vector<std::string> added = copyNewInputs(artifacts, seeds / "regressions");
    const FuzzerLog parsed = readFuzzerLog(log_file);
    const bool found = !status.success() || !added.empty();
    findings += found ? 1 : 0;
    Json entry = Json::object();
    entry["target"] = t;
    entry["runs"] = orNull(parsed.runs);
    entry["cov"] = orNull(parsed.cov);
    entry["exit"] = status.describe();
    entry["found"] = found;
    entry["new_inputs"] = added;
    entry["error"] = overran ? fmt::format("still running {:.0f} s past --seconds: killed", kOverrunS)
                             : (found ? parsed.first_error : "");
    entry["log"] = log_file.string();
    results.push_back(entry);
  }
  meter.finish();
  for (const Json& r : results) {
    log(fmt::format("  {:<17} runs {:<9} cov {:<6} {}", r["target"].get<std::string>(), r["runs"].dump(), r["cov"].dump(),
                    r["found"].get<bool>() ? fmt::format("FOUND {} ({}): {}", r["new_inputs"].size(),
                                                         r["exit"].get<std::string>(), r["error"].get<std::string>())
                                           : "ok"));
  }
  Json summary = Json::object();
  summary["seconds_per_target"] = std::stoll(o.seconds);
  summary["findings"] = findings;
  summary["regressions"] = (corpus / "<target>" / "regressions").string();
  summary["targets"] = results;
  std::cout << summary.dump() << std::endl;
  if (findings > 0) {
    log(fmt::format("error: fuzz: {} target(s) found a crash, leak or timeout; ctest replays them (test_fuzz_regressions)",
                    findings));
    return 1;
  }
  return 0;
}

}  // namespace deepbin::launcher
