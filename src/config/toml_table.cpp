// TableReader / TableWriter: typed, located reads of one TOML table and its shortest
// round-trip writer.
#include "config/toml_table.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <sstream>

namespace deepbin::config {
namespace {

const char* typeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "nothing";
  }
}

/// The node as TOML text (strings quoted), shortened for error messages.
std::string nodeText(const toml::node& node) {
  std::string text;
  if (const auto* f = node.as_floating_point()) {
    text = tomlFloat(f->get());
  } else if (node.is_table()) {
    text = "{...}";
  } else {
    std::ostringstream out;
    node.visit([&](const auto& n) { out << n; });
    text = out.str();
  }
  if (text.size() > 60) {
    std::size_t cut = 57;
    while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;  // not inside a UTF-8 character
    text = text.substr(0, cut) + "...";
  }
  return text;
}

bool isIdentifierChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}

/// Position of `word` in `text` as a whole identifier, npos when absent.
std::size_t findWord(const std::string& text, const std::string& word) {
  for (std::size_t at = text.find(word); at != std::string::npos; at = text.find(word, at + 1)) {
    const bool starts = at == 0 || !isIdentifierChar(text[at - 1]);
    const std::size_t end = at + word.size();
    const bool ends = end == text.size() || !isIdentifierChar(text[end]);
    if (starts && ends) return at;
  }
  return std::string::npos;
}

}  // namespace

std::string tomlFloat(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  std::string text = fmt::format("{}", value);  // shortest representation that round-trips
  if (text.find_first_of(".eE") == std::string::npos) text += ".0";
  return text;
}

std::string locationPrefix(const std::string& source_name, const std::optional<toml::source_position>& where) {
  if (where && *where) return fmt::format("{}:{}:{}: ", source_name, where->line, where->column);
  return source_name + ": ";
}

// ---------------------------------------------------------------------------------------
// TableReader

TableReader::TableReader(const toml::table* table, std::string table_path, std::string source_name,
                         std::optional<toml::source_position> table_where)
    : table_(table),
      table_path_(std::move(table_path)),
      source_name_(std::move(source_name)),
      table_where_(table_where),
      records_(std::make_shared<std::vector<KeyRecord>>()) {}

void TableReader::fail(std::string_view key, const std::optional<toml::source_position>& where,
                       const std::string& value_text, const std::string& problem) const {
  const std::optional<toml::source_position>& at = where ? where : table_where_;
  const std::string table = table_path_.empty() ? "" : "[" + table_path_ + "] ";
  throw ConfigError(fmt::format("{}{}{} = {}: {}", locationPrefix(source_name_, at), table, key, value_text, problem));
}

const toml::node* TableReader::find(std::string_view key, std::optional<toml::source_position>& where) {
  known_keys_.emplace(key);
  where.reset();
  if (!table_) return nullptr;
  const auto it = table_->find(key);
  if (it == table_->end()) return nullptr;
  where = it->first.source().begin;
  return &it->second;
}

void TableReader::record(std::string_view key, std::string value_text, std::optional<toml::source_position> where) {
  records_->push_back({table_path_, std::string(key), std::move(value_text), where});
}

void TableReader::read(std::string_view key, double& value) { readNumber(key, value, false); }
void TableReader::readFiniteOrInfinity(std::string_view key, double& value) { readNumber(key, value, true); }

void TableReader::readNumber(std::string_view key, double& value, bool allow_plus_infinity) {
  std::optional<toml::source_position> where;
  if (const toml::node* node = find(key, where)) {
    double read_value = 0.0;
    if (const auto* f = node->as_floating_point()) {
      read_value = f->get();
    } else if (const auto* i = node->as_integer()) {
      read_value = static_cast<double>(i->get());
    } else {
      fail(key, where, nodeText(*node), fmt::format("wrong type: {}, expected a number", typeName(*node)));
    }
    const bool infinity_ok = allow_plus_infinity && std::isinf(read_value) && read_value > 0;
    if (!std::isfinite(read_value) && !infinity_ok) {
      fail(key, where, nodeText(*node),
           allow_plus_infinity ? "out of range (must be a finite number or inf)" : "out of range (must be a finite number)");
    }
    value = read_value;
  }
  record(key, tomlFloat(value), where);
}

void TableReader::read(std::string_view key, int& value) {
  std::optional<toml::source_position> where;
  if (const toml::node* node = find(key, where)) {
    const auto* i = node->as_integer();
    if (!i) fail(key, where, nodeText(*node), fmt::format("wrong type: {}, expected an integer", typeName(*node)));
    const std::int64_t v = i->get();
    if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) {
      fail(key, where, nodeText(*node), "out of range (does not fit a 32-bit integer)");
    }
    value = static_cast<int>(v);
  }
  record(key, std::to_string(value), where);
}

void TableReader::read(std::string_view key, std::uint64_t& value) {
  std::optional<toml::source_position> where;
  if (const toml::node* node = find(key, where)) {
    const auto* i = node->as_integer();
    if (!i) fail(key, where, nodeText(*node), fmt::format("wrong type: {}, expected an integer", typeName(*node)));
    if (i->get() < 0) fail(key, where, nodeText(*node), "out of range (must be >= 0)");
    value = static_cast<std::uint64_t>(i->get());
  }
  record(key, std::to_string(value), where);
}

void TableReader::read(std::string_view key, bool& value) {
  std::optional<toml::source_position> where;
  if (const toml::node* node = find(key, where)) {
    const auto* b = node->as_boolean();
    if (!b) fail(key, where, nodeText(*node), fmt::format("wrong type: {}, expected true or false", typeName(*node)));
    value = b->get();
  }
  record(key, value ? "true" : "false", where);
}

void TableReader::read(std::string_view key, std::string& value) {
  std::optional<toml::source_position> where;
  if (const toml::node* node = find(key, where)) {
    const auto* s = node->as_string();
    if (!s) fail(key, where, nodeText(*node), fmt::format("wrong type: {}, expected a string", typeName(*node)));
    value = s->get();
  }
  record(key, nodeText(toml::value<std::string>(value)), where);
}

void TableReader::read(std::string_view key, std::vector<int>& value) {
  std::optional<toml::source_position> where;
  if (const toml::node* node = find(key, where)) {
    const auto* array = node->as_array();
    if (!array) {
      fail(key, where, nodeText(*node), fmt::format("wrong type: {}, expected an array of integers", typeName(*node)));
    }
    std::vector<int> read_value;
    for (std::size_t k = 0; k < array->size(); ++k) {
      const toml::node& element = *array->get(k);
      const auto* i = element.as_integer();
      if (!i) {
        fail(key, where, nodeText(*node),
             fmt::format("wrong type: element {} is {}, expected an integer", k, typeName(element)));
      }
      if (i->get() < std::numeric_limits<int>::min() || i->get() > std::numeric_limits<int>::max()) {
        fail(key, where, nodeText(*node), fmt::format("out of range (element {} does not fit a 32-bit integer)", k));
      }
      read_value.push_back(static_cast<int>(i->get()));
    }
    value = std::move(read_value);
  }
  record(key, fmt::format("[{}]", fmt::join(value, ", ")), where);
}

TableReader TableReader::subtable(std::string_view key, bool share_key_records) {
  std::optional<toml::source_position> where;
  const toml::node* node = find(key, where);
  const toml::table* sub = nullptr;
  if (node) {
    sub = node->as_table();
    if (!sub) fail(key, where, nodeText(*node), fmt::format("wrong type: {}, expected a table", typeName(*node)));
  }
  std::optional<toml::source_position> sub_where;
  if (sub && sub->source().begin) sub_where = sub->source().begin;
  const std::string sub_path = table_path_.empty() ? std::string(key) : table_path_ + "." + std::string(key);
  TableReader reader(sub, sub_path, source_name_, sub_where ? sub_where : table_where_);
  if (share_key_records) reader.records_ = records_;
  return reader;
}

void TableReader::finish() const {
  if (!table_) return;
  for (const auto& [key, node] : *table_) {
    if (known_keys_.count(key.str())) continue;
    std::string known;
    for (const std::string& k : known_keys_) known += (known.empty() ? "" : ", ") + k;
    fail(key.str(), key.source().begin, nodeText(node),
         std::string(table_path_.empty() ? "unknown table (known tables: " : "unknown key (known keys: ") + known + ")");
  }
}

void TableReader::validate(const std::function<void()>& check) const {
  try {
    check();
  } catch (const std::invalid_argument& error) {
    const std::string message = error.what();
    const KeyRecord* named = nullptr;
    std::size_t named_at = std::string::npos;
    for (const KeyRecord& record : *records_) {
      const std::size_t at = findWord(message, record.key);
      if (at == std::string::npos) continue;
      // Prefer keys written in the file (the user's change) over defaults, then the
      // earliest named, then the longest.
      const bool better =
          !named || (record.where.has_value() && !named->where.has_value()) ||
          (record.where.has_value() == named->where.has_value() &&
           (at < named_at || (at == named_at && record.key.size() > named->key.size())));
      if (better) {
        named = &record;
        named_at = at;
      }
    }
    if (!named) {
      throw ConfigError(fmt::format("{}[{}] out of range: {}", locationPrefix(source_name_, table_where_), table_path_,
                                    message));
    }
    const auto& at = named->where ? named->where : table_where_;
    throw ConfigError(fmt::format("{}[{}] {} = {}{}: out of range: {}", locationPrefix(source_name_, at),
                                  named->table_path, named->key, named->value_text,
                                  named->where ? "" : " (default)", message));
  }
}

// ---------------------------------------------------------------------------------------
// TableWriter

TableWriter::TableWriter(std::string table_path) : table_path_(std::move(table_path)) {}

void TableWriter::write(std::string_view key, double value) { lines_ += fmt::format("{} = {}\n", key, tomlFloat(value)); }
void TableWriter::write(std::string_view key, int value) { lines_ += fmt::format("{} = {}\n", key, value); }
void TableWriter::write(std::string_view key, std::uint64_t value) {
  if (value > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    throw ConfigError(fmt::format("[{}] {} = {}: TOML integers hold at most 2^63 - 1", table_path_, key, value));
  }
  lines_ += fmt::format("{} = {}\n", key, value);
}
void TableWriter::write(std::string_view key, bool value) { lines_ += fmt::format("{} = {}\n", key, value); }
void TableWriter::write(std::string_view key, const std::string& value) {
  std::ostringstream quoted;
  quoted << toml::value<std::string>(value);
  lines_ += fmt::format("{} = {}\n", key, quoted.str());
}
void TableWriter::write(std::string_view key, const std::vector<int>& value) {
  lines_ += fmt::format("{} = [{}]\n", key, fmt::join(value, ", "));
}

TableWriter& TableWriter::subtable(std::string_view key) {
  subtables_.push_back(std::make_unique<TableWriter>(table_path_ + "." + std::string(key)));
  return *subtables_.back();
}

std::string TableWriter::text() const {
  std::string out = "[" + table_path_ + "]\n" + lines_;
  for (const auto& sub : subtables_) out += "\n" + sub->text();
  return out;
}

}  // namespace deepbin::config
