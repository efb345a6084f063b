// The launcher's commands: eval, train, compare, replay, spy, bench and fuzz, doing what the bash script's
// functions of the same names did (same arguments, same files), with the supervisor:
// children in their own process groups, ready only when they say so, lcm-logger ready once it
// has recorded a probe, a child that dies reported at once with its log, every child stopped
// on SIGINT/SIGTERM. Options are kept as the text given, checked as the script checked them.
#pragma once

#include "launcher/launch_context.hpp"
#include "supervisor/supervisor.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace deepbin::launcher {

inline constexpr const char* kPolicies = "lowest|highest|random|greedy|greedy_highest|dqn";

struct EvalOptions {
  std::string policy;
  std::string episodes = "500";
  std::string seed;
  std::string catalog;
  std::string checkpoint;  // dqn
  std::string items;
  std::string config;
  std::string lcm_url;
  std::string workers;     // empty: the cores
  std::string out;
  bool snapshots = false;  // deepbin_render live beside the simulators: DIR/snapshots/
  std::string snapshot_episode;  // with snapshots: only this episode id (empty: every episode)
  std::vector<std::string> sets;  // --set section.key=value (config overrides, in order)
};

struct TrainOptions {
  std::string features;
  std::string model;
  std::string steps;
  std::string out;
  bool resume = false;
  std::string seed = "2";
  std::string catalog;
  std::string config;
  std::string lcm_url;
  std::string eval_episodes = "500";
  std::string eval_seed = "1";
  std::string workers;
  std::string epsilon_decay_steps;  // empty: the agent's default / the config's
  std::string lr_decay_steps;
  std::string ensemble;
  bool snapshots = false;  // for the final evaluation (EvalOptions::snapshots)
  std::vector<std::string> sets;  // --set section.key=value (config overrides, in order)
};

struct CompareOptions {
  std::vector<std::string> dirs;
  std::string out;  // empty: the first folder's parent (as deepbin_compare)
  std::vector<std::string> sets;  // --set section.key=value (config overrides, in order)
};

struct ReplayOptions {
  std::string dir;
  std::string episode;
  std::string catalog;
  std::string view = "oblique";
  std::string speed = "1";
  std::vector<std::string> sets;  // --set section.key=value (config overrides, in order)
};

struct SpyOptions {
  std::string lcm_url;
};

/// bench scale: throughput with 1, 2, 4 workers.
struct BenchScaleOptions {
  std::string seconds = "30";    // of recording per worker count
  std::string workers = "1 2 4";  // the worker counts, blank-separated
  std::string keep;               // keep the logs here (default: a temporary folder, removed)
  std::vector<std::string> sets;  // --set section.key=value (config overrides, in order)
};

/// bench soak: memory over minutes of training.
struct BenchSoakOptions {
  std::string minutes = "3";
  std::string replay_capacity = "2000";  // small, so the replay is full early
  std::string checkpoint_every = "2000";
  std::string sample_s = "5";            // RSS sampling period
  std::string keep;
  std::vector<std::string> sets;  // --set section.key=value (config overrides, in order)
};

/// bench flood: steps/s clean and under a junk flood.
struct BenchFloodOptions {
  std::string factor = "10";    // junk rate / the clean run's message rate per channel
  std::string episodes = "60";  // of the oracle evaluation
  std::string seconds = "20";   // of the training
  std::string keep;
  std::vector<std::string> sets;  // --set section.key=value (config overrides, in order)
};

/// fuzz: the libFuzzer targets of the fuzz build, S seconds each.
struct FuzzOptions {
  std::string seconds = "60";  // per target
  std::string target;          // empty: every target
  std::string fuzz_build;      // the clang build with -DDEEPBIN_FUZZ=ON (empty: <root>/build-fuzz)
  std::string corpus;          // seeds and regressions/ per target (empty: <root>/fuzz/corpus)
  bool check_only = false;     // validate the options and stop (the script, before building build-fuzz/)
};

/// The main job (run): baselines, a DQN trained beside them, compare, report.
struct RunOptions {
  bool quick = false;
  std::string episodes;     // empty: 500 (--quick: 20)
  std::string seed = "1";
  std::string train_steps;  // empty: 30000 (--quick: 800)
  std::string trainings;    // empty: 1; K: K networks, training seeds seed + 1 ... seed + K
  std::string config;
  std::vector<std::string> sets;  // --set section.key=value (config overrides, in order)
};

/// Runs one program to its end, supervised (its own group, stopped on a signal): stdout and
/// stderr to `log_path` (empty: the launcher's own), stdout to `stdout_path` when given.
supervisor::ExitStatus runToEnd(const LaunchContext& context, const std::string& name,
                                const std::vector<std::string>& argv, const std::string& log_path,
                                const std::string& stdout_path = "");

/// Throws LaunchError with the script's message for a bad option; `check_files`: also that
/// the files given exist (not for a check before the build).
void checkEvalOptions(const EvalOptions& options, bool check_files = true);
void checkTrainOptions(const TrainOptions& options, bool check_files = true);

/// Each returns the command's exit status; errors are LaunchError, supervisor::ChildFailed or
/// supervisor::StopRequested (the caller prints them; every child is stopped by then).
/// eval prints DIR/summary.json on stdout (unless `print_summary` is false).
int runEval(const LaunchContext& context, const EvalOptions& options, bool print_summary = true);
int runTrain(const LaunchContext& context, const TrainOptions& options);
/// `quiet`: deepbin_compare's table not printed.
int runCompare(const LaunchContext& context, const CompareOptions& options, bool quiet = false);
int runReplay(const LaunchContext& context, const ReplayOptions& options);
/// Writes runs/<UTC time>/ (every evaluation, dqn_train/, compare.*, graspdb/, report.md) and
/// prints report.md.
int runMain(const LaunchContext& context, const RunOptions& options);
/// Prints one JSON object (see bench_command.cpp).
int runBenchScale(const LaunchContext& context, const BenchScaleOptions& options);
int runBenchSoak(const LaunchContext& context, const BenchSoakOptions& options);
int runBenchFlood(const LaunchContext& context, const BenchFloodOptions& options);
/// The fuzz targets (CMake's DEEPBIN_FUZZ_TARGETS), in their order.
std::vector<std::string> fuzzTargets();
/// Runs each target (see fuzz_command.cpp); prints one JSON object; 1 when any found something.
int runFuzz(const LaunchContext& context, const FuzzOptions& options);
/// Replaces this process with lcm-spy (java); returns only on error (throws). Without a display
/// it throws at once, with one line saying so and what to use instead.
int runSpy(const LaunchContext& context, const SpyOptions& options);
/// Why lcm-spy could not open its window ("" when it can): `display` ($DISPLAY) unset or empty,
/// `java_tool_options` ($JAVA_TOOL_OPTIONS) asking for headless AWT, or the JRE of `java`
/// (a path to its bin/java, links followed) without its X11 library, as Debian's -headless JREs.
std::string spyDisplayProblem(const char* display, const char* java_tool_options, const std::filesystem::path& java);

}  // namespace deepbin::launcher
