// The exit stats channel: a child started with ChildSpec::stats_path finds the file in
// DEEPBIN_STATS_FILE (an inherited value and an old file never reach it), writeExitStats writes
// what readExitStats reads back (fractions from it), nothing without the variable, and a
// malformed file is an error naming the file and the field.
#include "supervisor/exit_stats.hpp"
#include "supervisor/supervisor.hpp"

#include "scratch_dir.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace sv = deepbin::supervisor;
namespace fs = std::filesystem;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path dir = deepbin::test::processScratchDir("deepbin_exit_stats_test");
  return dir / name;
}

std::string readText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

void writeText(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

/// What readExitStats throws for the file holding `text` (empty when it does not throw).
std::string readError(const std::string& name, const std::string& text) {
  writeText(scratch(name), text);
  try {
    sv::readExitStats(scratch(name).string());
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(ExitStats, WrittenToTheEnvironmentsFileAndReadBack) {
  const fs::path path = scratch("sim.stats.json");
  ::setenv(sv::kStatsFileEnvVar, path.c_str(), 1);
  sv::ExitStats written{"deepbin_sim", 20.0, 5.0, 7.5, {{"step", 4.25}, {"reset", 0.75}},
                        {{"steps", 1234}, {"malformed action rejected", 3}}};
  EXPECT_TRUE(sv::writeExitStats(written));
  ::unsetenv(sv::kStatsFileEnvVar);
  EXPECT_FALSE(fs::exists(path.string() + ".tmp." + std::to_string(::getpid()))) << "the temporary file is renamed";
  const sv::ExitStats read = sv::readExitStats(path.string());
  EXPECT_EQ(read.process, "deepbin_sim");
  EXPECT_DOUBLE_EQ(read.wall_s, 20.0);
  ASSERT_TRUE(read.busy_s.has_value());
  EXPECT_DOUBLE_EQ(*read.busy_s, 5.0);
  EXPECT_DOUBLE_EQ(read.cpu_s, 7.5);
  EXPECT_EQ(read.seconds, written.seconds);
  EXPECT_EQ(read.counts, written.counts);
  EXPECT_DOUBLE_EQ(*read.busyFraction(), 0.25);
  EXPECT_DOUBLE_EQ(*read.cpuFraction(), 0.375);
  EXPECT_EQ(read.count("malformed action rejected"), 3);
  EXPECT_EQ(read.count("never counted"), 0);
}

TEST(ExitStats, NoVariableNoFileAndNoBusyTimeNoBusyFraction) {
  ::unsetenv(sv::kStatsFileEnvVar);
  EXPECT_FALSE(sv::writeExitStats({"deepbin_agent", 1.0, std::nullopt, 0.5, {}, {}}));
  sv::writeExitStatsFile(scratch("agent.stats.json").string(), {"deepbin_agent", 2.0, std::nullopt, 0.5, {}, {}});
  const sv::ExitStats read = sv::readExitStats(scratch("agent.stats.json").string());
  EXPECT_FALSE(read.busy_s.has_value());
  EXPECT_FALSE(read.busyFraction().has_value());
  EXPECT_DOUBLE_EQ(*read.cpuFraction(), 0.25);
  EXPECT_FALSE((sv::ExitStats{"x", 0.0, 1.0, 1.0, {}, {}}.cpuFraction().has_value())) << "no wall time, no fraction";
}

TEST(ExitStats, PathBesideTheLog) {
  EXPECT_EQ(sv::statsPathForLog("/tmp/run/sim_2.log"), "/tmp/run/sim_2.stats.json");
  EXPECT_EQ(sv::statsPathForLog("/tmp/run/agent.out"), "/tmp/run/agent.out.stats.json");
  EXPECT_EQ(sv::statsPathForLog(""), "");
}

TEST(ExitStats, MalformedFilesNamedWithTheField) {
  EXPECT_NE(readError("a.json", "not json").find("a.json: not a JSON object"), std::string::npos);
  EXPECT_NE(readError("b.json", R"({"cpu_s": 1})").find("b.json: field 'wall_s' missing"), std::string::npos);
  EXPECT_NE(readError("c.json", R"({"wall_s": "9", "cpu_s": 1})").find("'wall_s' missing or not a number"),
            std::string::npos);
  EXPECT_NE(readError("d.json", R"({"wall_s": 1, "cpu_s": 1, "counts": {"steps": 1.5}})").find("counts.steps is not a whole number"),
            std::string::npos);
  EXPECT_NE(readError("e.json", R"({"wall_s": 1, "cpu_s": 1, "seconds": []})").find("'seconds' is not an object"),
            std::string::npos);
  EXPECT_NE(readError("f.json", R"({"wall_s": 1, "cpu_s": 1, "busy_s": true})").find("'busy_s'"), std::string::npos);
  EXPECT_EQ(readError("g.json", R"({"wall_s": 1, "cpu_s": 1, "busy_s": null})"), "");
  EXPECT_THROW(sv::readExitStats(scratch("missing.json").string()), std::runtime_error);
}

TEST(ExitStats, ChildGetsItsOwnFileNeverAnInheritedOneNorAnOldOne) {
  ::setenv(sv::kStatsFileEnvVar, "/inherited/stats.json", 1);
  sv::Supervisor::Options options;
  options.guard_path = std::string(DEEPBIN_BUILD_DIR) + "/apps/deepbin_child_guard";
  sv::Supervisor supervisor(options);
  const fs::path stats = scratch("child.stats.json");
  writeText(stats, "an old run's stats");
  sv::ChildSpec with;
  with.name = "with stats";
  with.argv = {"/bin/sh", "-c", "test -e \"$DEEPBIN_STATS_FILE\" && echo old; echo \"file=$DEEPBIN_STATS_FILE\""};
  with.log_path = scratch("with.log").string();
  with.stats_path = stats.string();
  with.service = false;
  sv::ChildSpec without = with;
  without.name = "without stats";
  without.log_path = scratch("without.log").string();
  without.stats_path.clear();
  EXPECT_TRUE(supervisor.waitExit(supervisor.start(with)).success());
  EXPECT_TRUE(supervisor.waitExit(supervisor.start(without)).success());
  ::unsetenv(sv::kStatsFileEnvVar);
  EXPECT_EQ(readText(with.log_path), "file=" + stats.string() + "\n");
  EXPECT_EQ(readText(without.log_path), "file=\n");
}

}  // namespace
