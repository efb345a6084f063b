// The grasp database cache path of a run (see graspdb_cache.hpp).
#include "launcher/graspdb_cache.hpp"

#include "config/config_identity.hpp"

#include <stdexcept>

namespace deepbin::launcher {

std::string graspdbCachePath(const LaunchContext& context, const std::string& catalog_dir,
                             const std::string& config_path, const std::vector<std::string>& sets) {
  try {
    return (context.build / "graspdb" / graspdbCacheFileName(catalog_dir, config_path, sets)).string();
  } catch (const std::runtime_error& e) {  // ConfigError, a catalog folder that cannot be resolved
    throw LaunchError(e.what());
  }
}

}  // namespace deepbin::launcher
