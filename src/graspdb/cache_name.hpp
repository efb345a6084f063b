// The grasp database cache file's name for a catalog and a run config, the one definition the
// launcher (build/apps/deepbin, `deepbin graspdb-path` for the script) and the Python package
// (deepbin._core) use: "builtin.bin", or "<catalog folder name>-<cksum of its real path>.bin",
// plus "-config<cksum>" when the config's [gripper], [grasps], [grasps.quality] or [catalog]
// lines differ from the default config's (a config that changes only the sim, planner or learner
// shares the default's file). The names are those the earlier bash script gave, so existing
// caches are reused. Only a name: loading checks the file's own hash and rebuilds a stale one.
#pragma once

#include <cstdint>
#include <string>

namespace deepbin {

/// POSIX cksum's CRC of `data` (what `printf %s DATA | cksum` prints first).
std::uint32_t posixCksum(const std::string& data);

/// The key = value lines of the tables the grasp database depends on, comments dropped and
/// blanks collapsed, joined by newlines (no final one); throws std::runtime_error naming the
/// file when it cannot be read.
std::string graspTables(const std::string& config_path);

/// The cache file's name for `catalog_dir` (empty: the built-in catalog) and `config_path`
/// (empty: every default), `default_config_path` being configs/default.toml. Throws
/// std::runtime_error naming the folder or file that cannot be read.
std::string graspdbCacheFileName(const std::string& catalog_dir, const std::string& config_path,
                                 const std::string& default_config_path);

}  // namespace deepbin
