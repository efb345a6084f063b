// Tests of `deepbin spy` without a display: spyDisplayProblem names the missing DISPLAY, a
// headless JAVA_TOOL_OPTIONS and a JRE without its X11 library; build/apps/deepbin spy with
// DISPLAY unset prints one line saying so and what to use instead, and exits non-zero.
#include "apps/process_harness.hpp"
#include "launcher/commands.hpp"

#include "scratch_dir.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

namespace fs = std::filesystem;
namespace th = deepbin::test_harness;
using deepbin::launcher::spyDisplayProblem;

namespace {

/// A fake JRE home under the scratch folder: bin/java, and lib/libawt_xawt.so when `with_x11`.
fs::path fakeJava(const std::string& name, bool with_x11) {
  const fs::path home = deepbin::test::processScratchDir("deepbin_spy_test") / name;
  fs::create_directories(home / "bin");
  fs::create_directories(home / "lib");
  th::writeFile(home / "bin" / "java", "");
  if (with_x11) th::writeFile(home / "lib" / "libawt_xawt.so", "");
  return home / "bin" / "java";
}

/// Sets (or, for nullopt, unsets) an environment variable for the life of the object.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, std::optional<std::string> value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) {
      ::setenv(name, value->c_str(), 1);
    } else {
      ::unsetenv(name);
    }
  }
  ~ScopedEnv() {
    if (old_) {
      ::setenv(name_, old_->c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(SpyDisplay, NamesWhatIsMissing) {
  const fs::path full = fakeJava("full", true);
  const fs::path headless = fakeJava("headless", false);
  EXPECT_EQ(spyDisplayProblem(":0", nullptr, full), "");
  EXPECT_EQ(spyDisplayProblem(":0", "-Xmx1g", full), "");
  EXPECT_EQ(spyDisplayProblem(nullptr, nullptr, full), "DISPLAY is not set");
  EXPECT_EQ(spyDisplayProblem("", nullptr, full), "DISPLAY is not set");
  EXPECT_EQ(spyDisplayProblem(":0", "-Djava.awt.headless=true", full),
            "Java is headless (JAVA_TOOL_OPTIONS holds -Djava.awt.headless=true)");
  const std::string no_x11 = spyDisplayProblem("localhost:10.0", nullptr, headless);
  EXPECT_NE(no_x11.find("Java is headless (" + headless.parent_path().parent_path().string() +
                        " has no lib/libawt_xawt.so"),
            std::string::npos)
      << no_x11;
}

TEST(SpyDisplay, LauncherWithoutDisplaySaysSoInOneLine) {
  const ScopedEnv display("DISPLAY", std::nullopt);
  const ScopedEnv url("LCM_DEFAULT_URL", "udpm://239.255.76.67:7667?ttl=0");
  const fs::path log = deepbin::test::processScratchDir("deepbin_spy_test") / "spy.log";
  const pid_t pid = th::spawn({th::kApps + "deepbin", "spy"}, log.string());
  EXPECT_EQ(th::waitExitCodeFor(pid, 60.0), 1);  // at once, never java's window
  const std::string text = th::readFile(log);
  EXPECT_EQ(text,
            "[deepbin] error: spy: lcm-spy opens a window, but DISPLAY is not set: run spy with a display (a desktop "
            "session, or ssh -X), or record the bus with 'lcm-logger --lcm-url=udpm://239.255.76.67:7667?ttl=0' "
            "and look at a run with './deepbin replay'\n");
  EXPECT_EQ(text.find("Exception"), std::string::npos);
}

}  // namespace
