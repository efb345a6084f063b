// One command-line override of a config key ("--set section.key=value") applied to a parsed
// TOML document, before run_config.cpp reads its tables: the overridden key is then checked by
// the same readers as the file's (unknown key: the known keys listed; wrong type named).
#pragma once

#include <toml++/toml.h>

#include <string_view>

namespace deepbin::config {

/// Sets `path` = `value` in `document` for "path=value": `path` is dotted bare keys, at least
/// a table and a key ("sim.erp", "sim.crate.inner_size_m"), the tables on the way made when
/// absent; `value` is one TOML value (0.2, 3, true, "text", [1, 2], {a = 1}). Throws
/// ConfigError naming the assignment for a missing '=', a bad path, a value that is not TOML
/// or a path through a key that is not a table. The key carries no source position, so errors
/// about it name the source without line:column.
void applyOverride(toml::table& document, std::string_view assignment);

}  // namespace deepbin::config
