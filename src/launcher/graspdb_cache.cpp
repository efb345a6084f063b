// The grasp database cache path of a run (see graspdb_cache.hpp).
#include "launcher/graspdb_cache.hpp"

#include "graspdb/cache_name.hpp"

#include <stdexcept>

namespace deepbin::launcher {

std::string graspdbCachePath(const LaunchContext& context, const std::string& catalog_dir,
                             const std::string& config_path) {
  try {
    const std::string name =
        graspdbCacheFileName(catalog_dir, config_path, (context.root / "configs" / "default.toml").string());
    return (context.build / "graspdb" / name).string();
  } catch (const std::runtime_error& e) {
    throw LaunchError(e.what());
  }
}

}  // namespace deepbin::launcher
