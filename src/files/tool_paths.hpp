// The external tools deepbin starts (the launcher's lcm-logger, lcm-logplayer, gnuplot, nice;
// the grasp database's gnuplot), resolved by absolute path (never the first one on PATH: the
// PyPI `lcm` package puts Python wrappers named lcm-logger there that leave the real binary
// running when stopped).
#pragma once

#include <string>

namespace deepbin {

/// "/usr/bin/<name>" when it is an executable ELF binary (the Debian package's); throws
/// std::runtime_error naming the path, what is wrong and `debian_package` otherwise.
std::string resolveDebianTool(const std::string& name, const std::string& debian_package);

}  // namespace deepbin
