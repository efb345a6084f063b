// Reading and writing one TOML table of a config file into/from a plain struct, field by
// field: types checked, unknown keys refused, errors located (file:line:column, key, value).
// The building blocks of run_config.cpp; a new config table uses the same two classes.
#pragma once

#include "config/run_config.hpp"

#include <toml++/toml.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace deepbin::config {

/// One key a TableReader was asked for: where it is in the file (if it is) and its value.
struct KeyRecord {
  std::string table_path;                     // "sim.crate"
  std::string key;                            // "inner_size_m"
  std::string value_text;                     // the value as TOML text
  std::optional<toml::source_position> where; // set when the key is in the file
};

/// Reads the keys of one table (absent table = all defaults). Every read* leaves `value`
/// untouched when the key is absent and throws ConfigError when the key has the wrong
/// type or a value the field cannot hold. finish() refuses keys nobody read.
class TableReader {
 public:
  /// `table` may be null (the table is not in the file).
  TableReader(const toml::table* table, std::string table_path, std::string source_name,
              std::optional<toml::source_position> table_where = std::nullopt);

  void read(std::string_view key, double& value);        // TOML float or integer; finite
  /// As read(double) but TOML `inf` (+infinity) is accepted too, for "no limit" values.
  void readFiniteOrInfinity(std::string_view key, double& value);
  void read(std::string_view key, int& value);           // TOML integer within int
  void read(std::string_view key, std::uint64_t& value); // TOML integer >= 0
  void read(std::string_view key, bool& value);
  void read(std::string_view key, std::string& value);
  void read(std::string_view key, std::vector<int>& value);  // array of integers within int

  /// The sub-table `key` ([table_path.key]). With `share_key_records` it shares this
  /// reader's key records, so that validate() on this reader also locates keys of the
  /// sub-table; the top-level tables of a file are read with fresh records.
  TableReader subtable(std::string_view key, bool share_key_records = true);

  /// Throws ConfigError naming the first key of the table that no read*/subtable asked for.
  void finish() const;

  /// Runs `check` (a struct's validate()); a std::invalid_argument it throws becomes a
  /// ConfigError located at the key its message names (read here or in a sub-table; keys
  /// present in the file first, then the earliest named), with that key's value, followed
  /// by the original message.
  void validate(const std::function<void()>& check) const;

  const std::string& tablePath() const { return table_path_; }

 private:
  void readNumber(std::string_view key, double& value, bool allow_plus_infinity);
  const toml::node* find(std::string_view key, std::optional<toml::source_position>& where);
  void record(std::string_view key, std::string value_text, std::optional<toml::source_position> where);
  [[noreturn]] void fail(std::string_view key, const std::optional<toml::source_position>& where,
                         const std::string& value_text, const std::string& problem) const;

  const toml::table* table_;
  std::string table_path_;
  std::string source_name_;
  std::optional<toml::source_position> table_where_;
  std::set<std::string, std::less<>> known_keys_;
  std::shared_ptr<std::vector<KeyRecord>> records_;
};

/// Writes one table: "[table_path]" then "key = value" lines in call order, then the
/// sub-tables. Values use shortest round-trip decimals (floats always with '.' or 'e').
class TableWriter {
 public:
  explicit TableWriter(std::string table_path);

  void write(std::string_view key, double value);
  void write(std::string_view key, int value);
  void write(std::string_view key, std::uint64_t value);  // throws ConfigError when >= 2^63
  void write(std::string_view key, bool value);
  void write(std::string_view key, const std::string& value);
  void write(std::string_view key, const std::vector<int>& value);

  TableWriter& subtable(std::string_view key);  // written after this table's keys

  std::string text() const;

 private:
  std::string table_path_;
  std::string lines_;
  std::vector<std::unique_ptr<TableWriter>> subtables_;
};

/// TOML text of a double that parses back to the same bits (finite values).
std::string tomlFloat(double value);

/// "<file>:<line>:<column>: " or "<file>: ".
std::string locationPrefix(const std::string& source_name, const std::optional<toml::source_position>& where);

}  // namespace deepbin::config
