// The launcher's pieces without processes: grasp database cache names equal to the bash
// script's (cksum, the tables the database depends on), summary.json read as a typed struct
// with errors naming file and field, the progress text, private URLs.
#include "launcher/graspdb_cache.hpp"
#include "launcher/lcm_choice.hpp"
#include "launcher/progress_meter.hpp"
#include "launcher/results.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

namespace dl = deepbin::launcher;
namespace fs = std::filesystem;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("deepbin_launcher_units_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

void writeText(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

/// Output of a shell command (its first line).
std::string shellLine(const std::string& command) {
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return "";
  std::array<char, 4096> buffer{};
  std::string out;
  if (std::fgets(buffer.data(), buffer.size(), pipe) != nullptr) out = buffer.data();
  ::pclose(pipe);
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

dl::LaunchContext context() {
  dl::LaunchContext c;
  c.root = DEEPBIN_SOURCE_DIR;
  c.build = "/build";
  c.apps = "/build/apps";
  return c;
}

/// The bash script's graspdb_cache_path for (catalog, config), with BUILD=/build.
std::string bashCachePath(const std::string& catalog, const std::string& config) {
  const std::string script = std::string(DEEPBIN_SOURCE_DIR) + "/deepbin";
  return shellLine("bash -c 'ROOT=\"" + std::string(DEEPBIN_SOURCE_DIR) + "\"; BUILD=/build; eval \"$(sed -n \"/^grasp_tables() {/,/^}/p;/^graspdb_cache_path() {/,/^}/p\" " +
                   script + ")\"; graspdb_cache_path \"$0\" \"$1\"' '" + catalog + "' '" + config + "'");
}

}  // namespace

TEST(GraspdbCache, CksumAsPosix) {
  for (const std::string& text : std::vector<std::string>{"", "a", "hello world\n", "/work/shared/meshes/random_objects\n",
                                 std::string(300, 'x')}) {
    const fs::path file = scratch("cksum.txt");
    writeText(file, text);
    const std::string expected = shellLine("cksum < '" + file.string() + "' | cut -d' ' -f1");
    EXPECT_EQ(std::to_string(dl::posixCksum(text)), expected) << "text of " << text.size() << " bytes";
  }
}

TEST(GraspdbCache, NamesEqualTheScripts) {
  const std::string root = DEEPBIN_SOURCE_DIR;
  writeText(scratch("g1.toml"), "[gripper]\nmax_opening_m = 0.04  # narrower\n\n[learner]\nbatch_size = 4\n");
  writeText(scratch("g2.toml"), "  [ gripper ]  # the jaws\n\tmax_opening_m   =   0.045\t\n# only a comment\n\n");
  writeText(scratch("q.toml"), "[grasps.quality]\ncone_facets = 6\n[sim]\nerp = 0.3\n");
  writeText(scratch("learner.toml"), "[learner]\nbatch_size = 3\n");
  fs::create_directories(scratch("my catalog"));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", ""},
      {"", root + "/configs/default.toml"},
      {"", root + "/configs/seed_code.toml"},
      {"", root + "/configs/seed_honest.toml"},
      {"", scratch("g1.toml").string()},
      {"", scratch("g2.toml").string()},
      {"", scratch("q.toml").string()},
      {"", scratch("learner.toml").string()},
      {scratch("my catalog").string(), ""},
      {scratch("my catalog").string() + "/", scratch("g1.toml").string()},
  };
  std::set<std::string> distinct;
  for (const auto& [catalog, config] : cases) {
    const std::string ours = dl::graspdbCachePath(context(), catalog, config);
    EXPECT_EQ(ours, bashCachePath(catalog, config)) << "catalog '" << catalog << "', config '" << config << "'";
    distinct.insert(ours);
  }
  EXPECT_GE(distinct.size(), 5u) << "different grasp tables must give different names";
}

TEST(Results, SummaryReadAsTypedStruct) {
  const fs::path path = scratch("summary.json");
  writeText(path, R"({"policy": "greedy", "episodes": 20, "mean_return": 2.5, "ci95": null, "seed": 3,
                      "lcm_url": "udpm://239.255.76.67:30000?ttl=0", "wall_s": 12.5, "steps_total": 190})");
  const dl::RunSummary s = dl::readRunSummary(path.string());
  EXPECT_EQ(s.policy, "greedy");
  EXPECT_EQ(s.episodes, 20);
  EXPECT_DOUBLE_EQ(s.mean_return, 2.5);
  EXPECT_FALSE(s.ci95.has_value());
  EXPECT_EQ(s.steps_total, 190);
}

TEST(Results, BadSummaryNamesFileAndField) {
  const fs::path path = scratch("bad_summary.json");
  writeText(path, R"({"policy": "greedy", "episodes": "twenty"})");
  try {
    dl::readRunSummary(path.string());
    FAIL();
  } catch (const dl::LaunchError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'episodes'"), std::string::npos) << e.what();
  }
  writeText(path, "{not json");
  EXPECT_THROW(dl::readRunSummary(path.string()), dl::LaunchError);
  EXPECT_THROW(dl::readRunSummary(scratch("missing.json").string()), dl::LaunchError);
}

TEST(Progress, LinesParsedAndDescribedWithTimeLeft) {
  const auto p = dl::parseAgentProgress(
      R"({"episodes_done": 5, "episodes_wanted": 20, "steps_done": 50, "steps_wanted": 0, "running_return": 2.25, "elapsed_s": 10.0})");
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(dl::ProgressMeter::describe(*p), "5/20 episodes (25%), 0.50 episodes/s, return 2.250, 0:30 left");
  const auto t = dl::parseAgentProgress(
      R"({"episodes_done": 40, "episodes_wanted": 0, "steps_done": 6000, "steps_wanted": 60000, "running_return": -1.5, "elapsed_s": 600.0})");
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(dl::ProgressMeter::describe(*t), "6000/60000 steps (10%), 10.00 steps/s, return -1.500, 1:30:00 left");
  EXPECT_FALSE(dl::parseAgentProgress("not json").has_value());
  EXPECT_FALSE(dl::parseAgentProgress(R"({"episodes_done": 1})").has_value());
}

TEST(LcmChoice, PrivateUrlsStayOnHostAndDiffer) {
  ::unsetenv("LCM_DEFAULT_URL");
  std::set<std::string> urls;
  for (int i = 0; i < 20; ++i) {
    const std::string url = dl::chooseLcmUrl("", dl::UrlFallback::Private);
    EXPECT_EQ(url.rfind("udpm://239.255.76.67:", 0), 0u) << url;
    EXPECT_NE(url.find("?ttl=0"), std::string::npos) << url;
    urls.insert(url);
  }
  EXPECT_GE(urls.size(), 15u) << "random ports";
  EXPECT_EQ(dl::chooseLcmUrl("memq://", dl::UrlFallback::Private), "memq://");
  ::setenv("LCM_DEFAULT_URL", "udpm://239.255.76.67:7777?ttl=0", 1);
  EXPECT_EQ(dl::chooseLcmUrl("", dl::UrlFallback::Private), "udpm://239.255.76.67:7777?ttl=0");
  ::unsetenv("LCM_DEFAULT_URL");
  EXPECT_EQ(dl::chooseLcmUrl("", dl::UrlFallback::LcmDefault), "udpm://239.255.76.67:7667?ttl=0");
}
