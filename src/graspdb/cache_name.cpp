// Grasp database cache file names (see cache_name.hpp).
#include "graspdb/cache_name.hpp"

#include <array>
#include <filesystem>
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

std::string graspdbCacheName(const std::string& catalog_dir, const std::string& tables_identity,
                             const std::string& default_tables_identity) {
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
  if (tables_identity != default_tables_identity) name += "-config" + std::to_string(posixCksum(tables_identity));
  return name + ".bin";
}

}  // namespace deepbin
