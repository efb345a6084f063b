// The grasp database cache file of a catalog and config, named as the bash script named it
// (so existing caches are reused): build/graspdb/builtin.bin, or <catalog folder name>-<cksum
// of its absolute path>.bin, plus -config<cksum> when the config's [gripper], [grasps],
// [grasps.quality] or [catalog] lines differ from configs/default.toml's. Only a name: the
// planner checks the file's own hash and rebuilds a stale one.
#pragma once

#include "launcher/launch_context.hpp"

#include <cstdint>
#include <string>

namespace deepbin::launcher {

/// POSIX cksum's CRC of `data` (what `printf %s DATA | cksum` prints first).
std::uint32_t posixCksum(const std::string& data);

/// The key = value lines of the tables the grasp database depends on, comments dropped and
/// blanks collapsed, joined by newlines (no final one); throws LaunchError when unreadable.
std::string graspTables(const std::string& config_path);

/// The cache file for `catalog_dir` (empty: built-in) and `config_path` (empty: defaults).
std::string graspdbCachePath(const LaunchContext& context, const std::string& catalog_dir,
                             const std::string& config_path);

}  // namespace deepbin::launcher
