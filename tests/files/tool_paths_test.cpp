// Tests of resolveDebianTool: Debian's binaries by their /usr/bin path, a missing tool named
// with its package, a wrapper script refused.
#include "files/tool_paths.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace deepbin {
namespace {

TEST(ToolPaths, DebianBinariesByPathScriptsRefused) {
  EXPECT_EQ(resolveDebianTool("lcm-logger", "liblcm-bin"), "/usr/bin/lcm-logger");
  EXPECT_EQ(resolveDebianTool("lcm-logplayer", "liblcm-bin"), "/usr/bin/lcm-logplayer");
  try {
    resolveDebianTool("deepbin-no-such-tool", "some-package");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("some-package"), std::string::npos) << e.what();
  }
  // /usr/bin/ldd is a shell script (libc-bin): a wrapper script is refused.
  EXPECT_THROW(resolveDebianTool("ldd", "libc-bin"), std::runtime_error);
}

}  // namespace
}  // namespace deepbin
