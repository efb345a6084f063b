// --set section.key=value applied to a parsed config document (see config_override.hpp).
#include "config/config_override.hpp"

#include "config/toml_text.hpp"

#include "config/run_config.hpp"

#include <fmt/format.h>

#include <string>
#include <vector>

namespace deepbin::config {
namespace {

std::string_view trimmed(std::string_view text) {
  const std::size_t first = text.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  return text.substr(first, text.find_last_not_of(" \t") - first + 1);
}

bool isBareKey(std::string_view key) {
  if (key.empty()) return false;
  for (const char c : key) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

}  // namespace

void applyOverride(toml::table& document, std::string_view assignment) {
  const std::size_t equals = assignment.find('=');
  if (equals == std::string_view::npos) {
    throw ConfigError(fmt::format("--set {}: expected section.key=value (e.g. sim.erp=0.3)", assignment));
  }
  const std::string_view path = trimmed(assignment.substr(0, equals));
  const std::string_view value_text = trimmed(assignment.substr(equals + 1));
  std::vector<std::string> keys;
  for (std::size_t start = 0;;) {
    const std::size_t dot = path.find('.', start);
    keys.emplace_back(path.substr(start, dot == std::string_view::npos ? std::string_view::npos : dot - start));
    if (!isBareKey(keys.back())) {
      throw ConfigError(fmt::format("--set {}: '{}' is not a dotted path of keys (letters, digits, _ and -)",
                                    assignment, path));
    }
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  if (keys.size() < 2) {
    throw ConfigError(fmt::format("--set {}: '{}' names no key of a table (expected section.key, e.g. sim.erp)",
                                  assignment, path));
  }
  toml::table parsed;
  try {
    // (Through the same UTF-8 check and rewrite as a file's text: toml++ 3.3 must not see some
    // non-ASCII characters, see config/toml_text.hpp.)
    parsed = toml::parse(config::utf8TomlForParser("value = " + std::string(value_text), "--set " + std::string(path)),
                         "--set " + std::string(path));
  } catch (const toml::parse_error& error) {
    throw ConfigError(fmt::format("--set {}: the value '{}' is not one TOML value ({}); strings need quotes, "
                                  "e.g. planner.check.mode='\"seed_code\"'",
                                  assignment, value_text, error.description()));
  }
  if (parsed.size() != 1 || !parsed.contains("value")) {
    throw ConfigError(fmt::format("--set {}: the value '{}' is not one TOML value", assignment, value_text));
  }
  toml::table* table = &document;
  std::string walked;
  for (std::size_t k = 0; k + 1 < keys.size(); ++k) {
    walked += (walked.empty() ? "" : ".") + keys[k];
    toml::node* child = table->get(keys[k]);
    if (child == nullptr) child = &table->insert(keys[k], toml::table{}).first->second;
    table = child->as_table();
    if (table == nullptr) throw ConfigError(fmt::format("--set {}: '{}' is a value, not a table", assignment, walked));
  }
  parsed.get("value")->visit([&](auto& value) { table->insert_or_assign(keys.back(), std::move(value)); });
}

}  // namespace deepbin::config
