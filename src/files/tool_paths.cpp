// Debian tools by absolute path, checked to be real executables (see tool_paths.hpp).
#include "files/tool_paths.hpp"

#include <unistd.h>

#include <fmt/format.h>

#include <fstream>
#include <stdexcept>

namespace deepbin {

std::string resolveDebianTool(const std::string& name, const std::string& debian_package) {
  const std::string path = "/usr/bin/" + name;
  if (::access(path.c_str(), X_OK) != 0) {
    throw std::runtime_error(fmt::format("{} is missing or not executable (Debian package {})", path, debian_package));
  }
  std::ifstream in(path, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  if (!in || magic[0] != 0x7f || magic[1] != 'E' || magic[2] != 'L' || magic[3] != 'F') {
    throw std::runtime_error(fmt::format("{} is not an executable binary (a wrapper script?); reinstall the Debian "
                                         "package {}", path, debian_package));
  }
  return path;
}

}  // namespace deepbin
