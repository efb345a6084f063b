// The grasp database cache file of a catalog and config in the build's graspdb/ folder; the
// name is graspdb/cache_name.hpp's (the one definition, shared with the Python package).
#pragma once

#include "launcher/launch_context.hpp"

#include <string>

namespace deepbin::launcher {

/// build/graspdb/<graspdbCacheFileName> for `catalog_dir` (empty: built-in) and `config_path`
/// (empty: defaults); throws LaunchError naming what cannot be read.
std::string graspdbCachePath(const LaunchContext& context, const std::string& catalog_dir,
                             const std::string& config_path);

}  // namespace deepbin::launcher
