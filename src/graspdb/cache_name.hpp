// The grasp database cache file's name from a catalog folder and the identity of the config
// tables the database depends on: "builtin.bin", or "<catalog folder name>-<cksum of its real
// path>.bin", plus "-config<cksum of the identity>" when that identity differs from the
// default config's. The identities are canonical text computed from the parsed config by
// config/config_identity.hpp (config depends on graspdb, so they cannot be computed here);
// its graspdbCacheFileName is what the launcher (`deepbin graspdb-path`, used by the script)
// and the Python package (deepbin._core) call. Only a name: loading checks the file's own hash
// and rebuilds a stale one.
#pragma once

#include <cstdint>
#include <string>

namespace deepbin {

/// POSIX cksum's CRC of `data` (what `printf %s DATA | cksum` prints first).
std::uint32_t posixCksum(const std::string& data);

/// The cache file's name for `catalog_dir` (empty: the built-in catalog), `tables_identity`
/// being the run config's and `default_tables_identity` the default config's. Throws
/// std::runtime_error naming a catalog folder that cannot be resolved.
std::string graspdbCacheName(const std::string& catalog_dir, const std::string& tables_identity,
                             const std::string& default_tables_identity);

}  // namespace deepbin
