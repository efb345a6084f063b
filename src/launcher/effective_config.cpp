// The effective run config of a command (see effective_config.hpp).
#include "launcher/effective_config.hpp"

#include "config/config_identity.hpp"
#include "launcher/launch_context.hpp"

#include <fstream>

namespace deepbin::launcher {
namespace {

RunConfig effectiveConfig(const std::string& config_file, const std::vector<std::string>& sets) {
  try {
    return loadRunConfigWithOverrides(config_file, sets);
  } catch (const ConfigError& e) {
    throw LaunchError(std::string("bad config: ") + e.what());
  }
}

}  // namespace

void checkEffectiveConfig(const std::string& config_file, const std::vector<std::string>& sets) {
  effectiveConfig(config_file, sets);
}

std::string writeEffectiveConfig(const std::filesystem::path& path, const std::string& config_file,
                                 const std::vector<std::string>& sets) {
  const std::string text = dumpRunConfig(effectiveConfig(config_file, sets));
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out.flush()) throw LaunchError("cannot write the effective config '" + path.string() + "'");
  return path.string();
}

}  // namespace deepbin::launcher
