// The grasp database cache file of a catalog and config in the build's graspdb/ folder; the
// name is config/config_identity.hpp's graspdbCacheFileName (the one definition, shared with
// the Python package), from the parsed config's grasp-database identity.
#pragma once

#include "launcher/launch_context.hpp"

#include <string>
#include <vector>

namespace deepbin::launcher {

/// build/graspdb/<graspdbCacheFileName> for `catalog_dir` (empty: built-in), `config_path`
/// (empty: defaults) and the --set overrides `sets`; throws LaunchError naming what cannot be
/// read or is not a valid config.
std::string graspdbCachePath(const LaunchContext& context, const std::string& catalog_dir,
                             const std::string& config_path, const std::vector<std::string>& sets = {});

}  // namespace deepbin::launcher
