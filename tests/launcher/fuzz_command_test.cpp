// `build/apps/deepbin fuzz` with a fake fuzz build (shell scripts standing in for the libFuzzer
// targets): every target is run with the seeds folder and the time limit, the seed maker runs
// for a target without seeds, a crash input the fuzzer leaves lands in
// <corpus>/<target>/regressions/ and is reported in the JSON summary (exit status 1), an
// unknown target is refused with the list, and SIGTERM stops the running fuzzer.
#include "apps/process_harness.hpp"

#include "scratch_dir.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/stat.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace fs = std::filesystem;
namespace th = deepbin::test_harness;

namespace {

const std::string kLauncher = th::kApps + "deepbin";
// Every target the launcher knows (CMake's DEEPBIN_FUZZ_TARGETS, as it is given them).
const std::vector<std::string> kTargets = [] {
  std::istringstream words(DEEPBIN_FUZZ_TARGETS);
  std::vector<std::string> names;
  for (std::string w; words >> w;) names.push_back(w);
  return names;
}();

fs::path scratch(const std::string& name) {
  const fs::path dir = deepbin::test::processScratchDir("deepbin_fuzz_command_test") / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void writeScript(const fs::path& path, const std::string& body) {
  th::writeFile(path, "#!/bin/sh\n" + body);
  ::chmod(path.c_str(), 0755);
}

/// A fuzz build whose targets are shell scripts: each records its arguments in
/// args_<target>.txt; `crashing` writes crash-0001 to its -artifact_prefix, prints a sanitizer
/// error and exits 1; `hanging` records its pid and sleeps; the others print clean stats.
fs::path fakeFuzzBuild(const fs::path& dir, const std::string& crashing, const std::string& hanging = "") {
  const std::string prefix =
      "for a in \"$@\"; do case \"$a\" in -artifact_prefix=*) prefix=\"${a#-artifact_prefix=}\" ;; esac; done\n";
  for (const std::string& t : kTargets) {
    const std::string record = "echo \"$@\" > '" + (dir / ("args_" + t + ".txt")).string() + "'\n";
    std::string body;
    if (t == crashing) {
      body = "printf 'the crashing bytes' > \"${prefix}crash-0001\"\n"
             "echo '==42==ERROR: AddressSanitizer: heap-buffer-overflow on address 0x602'\n"
             "echo 'stat::number_of_executed_units: 42'\necho '#42 DONE cov: 17 ft: 20'\nexit 1\n";
    } else if (t == hanging) {
      body = "echo $$ > '" + (dir / "hanging.pid").string() + "'\nexec sleep 120\n";
    } else {
      body = "echo 'stat::number_of_executed_units: 1000'\necho '#1000 DONE cov: 99 ft: 120'\n";
    }
    writeScript(dir / "fuzz" / ("fuzz_" + t), prefix + record + body);
  }
  // The seed maker: a seed for every target of the corpus folder it is given.
  std::string seeds;
  for (const std::string& t : kTargets) seeds += "mkdir -p \"$1/" + t + "\" && printf seed > \"$1/" + t + "/seed_made\"\n";
  writeScript(dir / "fuzz" / "fuzz_make_seed_corpus", seeds);
  return dir;
}

/// Starts the launcher with `args`, stdout into `out`, stderr into `err` (apart: the
/// harness's shared log file would let one overwrite the other).
pid_t startLauncher(const std::vector<std::string>& args, const fs::path& out, const fs::path& err) {
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::freopen(out.c_str(), "w", stdout);
    std::freopen(err.c_str(), "w", stderr);
    std::vector<char*> argv{const_cast<char*>(kLauncher.c_str())};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

/// The JSON line of the launcher's output (nothing parsed when there is none).
nlohmann::json summaryIn(const std::string& output) {
  std::istringstream lines(output);
  for (std::string line; std::getline(lines, line);) {
    if (!line.empty() && line[0] == '{') return nlohmann::json::parse(line);
  }
  return nlohmann::json();
}

TEST(FuzzCommand, CrashInputLandsInRegressionsAndIsReported) {
  const fs::path dir = scratch("crash");
  const fs::path build = fakeFuzzBuild(dir / "build-fuzz", "urdf"), corpus = dir / "corpus";
  for (const std::string& t : kTargets) th::writeFile(corpus / t / ("seed_" + t), "a seed");
  fs::remove_all(corpus / "mesh_obj");  // no seeds: the seed maker runs first
  const fs::path log = dir / "launcher.log", out = dir / "launcher.out";
  const pid_t launcher = startLauncher({"fuzz", "--seconds", "1", "--fuzz-build", build.string(), "--corpus",
                                        corpus.string()}, out, log);
  ASSERT_EQ(th::waitExitCodeFor(launcher, 120), 1) << th::readFile(log);
  const std::string output = th::readFile(out) + th::readFile(log);
  EXPECT_EQ(th::readFile(corpus / "urdf" / "regressions" / "crash-0001"), "the crashing bytes") << output;
  EXPECT_TRUE(fs::exists(corpus / "mesh_obj" / "seed_made")) << "the seed maker ran for the target without seeds";
  const std::string args = th::readFile(build / "args_pile_state.txt");
  EXPECT_NE(args.find((corpus / "pile_state").string()), std::string::npos) << args;
  EXPECT_NE(args.find("-max_total_time=1"), std::string::npos) << args;
  const nlohmann::json summary = summaryIn(output);
  ASSERT_TRUE(summary.is_object()) << output;
  EXPECT_EQ(summary["findings"], 1);
  ASSERT_EQ(summary["targets"].size(), kTargets.size());
  for (const nlohmann::json& t : summary["targets"]) {
    if (t["target"] == "urdf") {
      EXPECT_TRUE(t["found"].get<bool>());
      EXPECT_EQ(t["runs"], 42);
      EXPECT_EQ(t["cov"], 17);
      EXPECT_EQ(t["exit"], "exit status 1");
      ASSERT_EQ(t["new_inputs"].size(), 1u);
      EXPECT_EQ(t["new_inputs"][0], (corpus / "urdf" / "regressions" / "crash-0001").string());
      EXPECT_NE(t["error"].get<std::string>().find("AddressSanitizer: heap-buffer-overflow"), std::string::npos);
    } else {
      EXPECT_FALSE(t["found"].get<bool>()) << t.dump();
      EXPECT_EQ(t["runs"], 1000) << t.dump();
      EXPECT_TRUE(t["new_inputs"].empty()) << t.dump();
    }
  }
  EXPECT_NE(output.find("1 target(s) found a crash"), std::string::npos) << output;
}

TEST(FuzzCommand, UnknownTargetRefusedWithTheList) {
  const fs::path dir = scratch("unknown");
  const fs::path log = dir / "launcher.log";
  const pid_t launcher = th::spawn({kLauncher, "fuzz", "no_such_target", "--fuzz-build", (dir / "none").string()}, log.string());
  ASSERT_EQ(th::waitExitCodeFor(launcher, 60), 1) << th::readFile(log);
  EXPECT_NE(th::readFile(log).find("fuzz: unknown target 'no_such_target' (targets: " + std::string(DEEPBIN_FUZZ_TARGETS) +
                                   ")"),
            std::string::npos) << th::readFile(log);
}

// ./deepbin fuzz asks this before it installs clang and builds build-fuzz/ (minutes).
TEST(FuzzCommand, CheckOnlyValidatesWithoutAFuzzBuild) {
  const fs::path dir = scratch("check_only");
  const fs::path none = dir / "none";
  const pid_t good = th::spawn({kLauncher, "fuzz", "--check-only", "urdf", "--seconds", "5", "--fuzz-build", none.string()},
                               (dir / "good.log").string());
  EXPECT_EQ(th::waitExitCodeFor(good, 60), 0) << th::readFile(dir / "good.log");
  const pid_t typo = th::spawn({kLauncher, "fuzz", "--check-only", "urfd", "--fuzz-build", none.string()},
                               (dir / "typo.log").string());
  EXPECT_EQ(th::waitExitCodeFor(typo, 60), 1);
  EXPECT_NE(th::readFile(dir / "typo.log").find("fuzz: unknown target 'urfd'"), std::string::npos);
  const pid_t zero = th::spawn({kLauncher, "fuzz", "--check-only", "--seconds", "0", "--fuzz-build", none.string()},
                               (dir / "zero.log").string());
  EXPECT_EQ(th::waitExitCodeFor(zero, 60), 1);
  EXPECT_FALSE(fs::exists(none));  // nothing built or written
}

TEST(FuzzCommand, SigtermStopsTheRunningFuzzer) {
  const fs::path dir = scratch("sigterm");
  const fs::path build = fakeFuzzBuild(dir / "build-fuzz", "", "grasp_action"), corpus = dir / "corpus";
  th::writeFile(corpus / "grasp_action" / "seed_a", "a seed");
  const fs::path log = dir / "launcher.log";
  const pid_t launcher = th::spawn({kLauncher, "fuzz", "grasp_action", "--seconds", "100", "--fuzz-build",
                                    build.string(), "--corpus", corpus.string()}, log.string());
  const fs::path pid_file = build / "hanging.pid";
  for (int i = 0; i < 500 && th::readFile(pid_file).empty(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const pid_t fuzzer = std::stoi("0" + th::readFile(pid_file));
  ASSERT_GT(fuzzer, 0) << th::readFile(log);
  ::kill(launcher, SIGTERM);
  EXPECT_EQ(th::waitExitCodeFor(launcher, 30), 128 + SIGTERM) << th::readFile(log);
  EXPECT_NE(::kill(fuzzer, 0), 0) << "the fuzzer (pid " << fuzzer << ") outlived the launcher";
}

}  // namespace
