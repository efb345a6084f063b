// Grasp database cache file names (see cache_name.hpp).
#include "graspdb/cache_name.hpp"

#include <array>
#include <filesystem>
#include <fstream>
#include <regex>
#include <stdexcept>

namespace deepbin {
namespace {

std::array<std::uint32_t, 256> crcTable() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i << 24;
    for (int bit = 0; bit < 8; ++bit) c = (c & 0x80000000u) ? (c << 1) ^ 0x04C11DB7u : c << 1;
    table[i] = c;
  }
  return table;
}

bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

/// Runs of whitespace replaced by one space.
std::string collapseSpaces(const std::string& text) {
  std::string out;
  bool in_space = false;
  for (char c : text) {
    if (isSpace(c)) {
      if (!in_space) out += ' ';
      in_space = true;
    } else {
      out += c;
      in_space = false;
    }
  }
  return out;
}

}  // namespace

std::uint32_t posixCksum(const std::string& data) {
  static const std::array<std::uint32_t, 256> table = crcTable();
  std::uint32_t crc = 0;
  for (unsigned char byte : data) crc = (crc << 8) ^ table[((crc >> 24) ^ byte) & 0xff];
  for (std::uint64_t length = data.size(); length != 0; length >>= 8) {
    crc = (crc << 8) ^ table[((crc >> 24) ^ (length & 0xff)) & 0xff];
  }
  return ~crc;
}

std::string graspTables(const std::string& config_path) {
  std::ifstream in(config_path);
  if (!in) throw std::runtime_error("cannot read config file '" + config_path + "'");
  static const std::regex wanted(R"(^\[(gripper|grasps|grasps\.quality|catalog)\]$)");
  std::string table, line, out;
  while (std::getline(in, line)) {
    std::size_t first = 0;
    while (first < line.size() && isSpace(line[first])) ++first;
    if (first < line.size() && line[first] == '[') {  // a table header: comment and every blank dropped
      const std::string header = line.substr(0, line.find('#'));
      table.clear();
      for (char c : header) {
        if (!isSpace(c)) table += c;
      }
      continue;
    }
    if (!std::regex_match(table, wanted)) continue;
    if (first == line.size() || line[first] == '#') continue;  // blank or comment line
    std::string kept = line;
    const std::size_t hash = kept.find('#');
    if (hash != std::string::npos) {  // the comment and the blanks before it
      std::size_t end = hash;
      while (end > 0 && isSpace(kept[end - 1])) --end;
      kept.erase(end);
    }
    if (!out.empty()) out += '\n';
    out += collapseSpaces(kept);
  }
  return out;
}

std::string graspdbCacheFileName(const std::string& catalog_dir, const std::string& config_path,
                                 const std::string& default_config_path) {
  std::string name = "builtin";
  if (!catalog_dir.empty()) {
    std::error_code error;
    const std::filesystem::path real = std::filesystem::canonical(catalog_dir, error);
    if (error) throw std::runtime_error("catalog folder '" + catalog_dir + "': " + error.message());
    std::string base = catalog_dir;
    while (base.size() > 1 && base.back() == '/') base.pop_back();
    base = std::filesystem::path(base).filename().string();
    name = base + "-" + std::to_string(posixCksum(real.string() + "\n"));  // (realpath's output, newline included)
  }
  if (!config_path.empty()) {
    const std::string tables = graspTables(config_path);
    const std::string defaults = graspTables(default_config_path);
    if (!tables.empty() && tables != defaults) name += "-config" + std::to_string(posixCksum(tables));
  }
  return name + ".bin";
}

}  // namespace deepbin
