// What the input fuzz targets do with one input, shared by the libFuzzer targets (fuzz/) and
// the regression test (tests/fuzz_regressions/): run the real decoder/validator or loader,
// accept a clean rejection, and check properties of what was accepted. A property that fails
// throws PropertyViolation; any other exception or a crash is a finding too. The targets that
// go on to the consumers are in consumer_checks.hpp; fuzz_targets.hpp lists them all.
#pragma once

#include "catalog/catalog.hpp"
#include "config/run_config.hpp"
#include "transport/messages.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <type_traits>
#include <vector>

namespace deepbin::fuzz {

/// An accepted input broke a promise of the code under test (not a clean rejection).
class PropertyViolation : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

enum class Outcome { Accepted, Rejected };

inline void require(bool ok, const std::string& what) {
  if (!ok) throw PropertyViolation(what);
}

/// decodeMessage + validation. Accepted messages must convert to plain structs without
/// throwing and re-encode to exactly the input bytes.
template <class Message>
Outcome checkMessage(const std::uint8_t* data, std::size_t size) {
  const transport::ValidationLimits limits{32};  // a 32-item catalog: ids 0..31
  transport::Decoded<Message> decoded = transport::decodeMessage<Message>(data, size, limits);
  require(decoded.message.has_value() != !decoded.error.empty(), "decodeMessage: exactly one of message / error");
  if (!decoded) return Outcome::Rejected;
  if constexpr (!std::is_same_v<Message, deepbin::sim_info_t>) {  // (sim_info_t has no plain struct)
    try {
      (void)transport::fromMessage(*decoded.message, limits);
    } catch (const transport::MessageError& error) {
      throw PropertyViolation(std::string("fromMessage refused a validated message: ") + error.what());
    }
  }
  const std::vector<std::uint8_t> again = transport::encodeMessage(*decoded.message, limits);
  require(again.size() == size && std::memcmp(again.data(), data, size) == 0,
          "a decoded message does not re-encode to the same bytes");
  return Outcome::Accepted;
}

/// A folder of this process's own under the temp dir, for the bytes-as-a-file targets; removed
/// when the process exits normally (a crash keeps it, beside the crash input).
inline std::filesystem::path scratchDir(const std::string& what) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("deepbin_fuzz_" + what + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  static std::vector<std::filesystem::path> made;  // (each folder once; removed at exit)
  if (std::find(made.begin(), made.end(), dir) == made.end()) {
    if (made.empty()) {
      std::atexit([] {
        for (const std::filesystem::path& d : made) {
          std::error_code ignored;
          std::filesystem::remove_all(d, ignored);
        }
      });
    }
    made.push_back(dir);
  }
  return dir;
}

inline void writeFile(const std::filesystem::path& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) throw std::runtime_error("fuzz: cannot write " + path.string());
}

/// Properties of an imported item: parts with finite hulls, positive finite mass and volume,
/// finite symmetric inertia, centre of mass at the origin.
inline void requireSaneItem(const ItemModel& item) {
  require(!item.parts.empty(), "imported item has no parts");
  for (const ItemPart& part : item.parts) {
    require(part.hull.vertices.size() >= 4 && part.hull.faces.size() >= 4, "a part hull has < 4 vertices or faces");
    for (const auto& v : part.hull.vertices) require(v.allFinite(), "a hull vertex is not finite");
    for (const auto& f : part.hull.faces) {
      require(f.vertex_indices.size() >= 3, "a hull face has < 3 vertices");
      for (int i : f.vertex_indices) {
        require(i >= 0 && static_cast<std::size_t>(i) < part.hull.vertices.size(), "a hull face index out of range");
      }
    }
  }
  require(std::isfinite(item.mass.mass_kg) && item.mass.mass_kg > 0.0, "mass not positive and finite");
  require(std::isfinite(item.mass.volume_m3) && item.mass.volume_m3 > 0.0, "volume not positive and finite");
  require(item.mass.inertia_about_com.allFinite(), "inertia not finite");
  require(item.mass.center_of_mass.allFinite() && item.mass.center_of_mass.norm() < 1e-6 * (1.0 + item.bounds().diagonal().norm()),
          "centre of mass not at the item origin");
  for (const auto& v : item.visual_mesh.vertices) require(v.allFinite(), "a visual vertex is not finite");
  for (const auto& t : item.visual_mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      require(t[k] >= 0 && static_cast<std::size_t>(t[k]) < item.visual_mesh.vertices.size(),
              "a visual triangle index out of range");
    }
  }
}

/// Fuzzing limits: small meshes keep each run fast; the refusal path is fuzzed too.
inline ImportOptions fuzzImportOptions() {
  ImportOptions options;
  options.max_triangles = 20000;
  return options;
}

/// importItem on the bytes written as a mesh file with extension `extension` (".obj", ...).
inline Outcome checkMesh(const std::uint8_t* data, std::size_t size, const std::string& extension) {
  static const std::filesystem::path dir = scratchDir("mesh" + extension.substr(1));
  const std::filesystem::path file = dir / ("item" + extension);
  writeFile(file, data, size);
  try {
    requireSaneItem(importItem(file, fuzzImportOptions()));
    return Outcome::Accepted;
  } catch (const CatalogError&) {
    return Outcome::Rejected;
  } catch (const GeometryError&) {
    return Outcome::Rejected;
  }
}

/// A valid 1 cm cube as OBJ text (the mesh beside the fuzzed URDF).
inline std::string cubeObj() {
  std::string text;
  for (int i = 0; i < 8; ++i) {
    text += "v " + std::to_string(i & 1 ? 0.005 : -0.005) + " " + std::to_string(i & 2 ? 0.005 : -0.005) + " " +
            std::to_string(i & 4 ? 0.005 : -0.005) + "\n";
  }
  text += "f 1 3 4\nf 1 4 2\nf 5 6 8\nf 5 8 7\nf 1 2 6\nf 1 6 5\nf 3 7 8\nf 3 8 4\nf 1 5 7\nf 1 7 3\nf 2 4 8\nf 2 8 6\n";
  return text;
}

/// importItem of a valid cube mesh with the bytes as the URDF beside it.
inline Outcome checkUrdf(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path dir = scratchDir("urdf");
  static const std::filesystem::path mesh = [] {
    const std::filesystem::path file = dir / "cube.obj";
    const std::string text = cubeObj();
    writeFile(file, reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
    return file;
  }();
  writeFile(dir / "cube.urdf", data, size);
  try {
    const ItemModel item = importItem(mesh, fuzzImportOptions());
    requireSaneItem(item);
    require(item.friction < 0.0 || std::isfinite(item.friction), "friction not finite");
    require(item.color_rgb.allFinite(), "colour not finite");
    return Outcome::Accepted;
  } catch (const CatalogError&) {
    return Outcome::Rejected;
  } catch (const GeometryError&) {
    return Outcome::Rejected;
  }
}

/// parseRunConfig; an accepted config dumps to TOML that loads back to the same dump.
inline Outcome checkConfig(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  RunConfig config;
  try {
    config = parseRunConfig(text, "fuzz.toml");
  } catch (const ConfigError& error) {
    require(std::strlen(error.what()) > 0, "ConfigError without a message");
    return Outcome::Rejected;
  }
  std::string dumped;
  try {
    dumped = dumpRunConfig(config);
  } catch (const ConfigError&) {
    return Outcome::Accepted;  // a value TOML cannot write (seed >= 2^63) is reported, not a bug
  }
  try {
    require(dumpRunConfig(parseRunConfig(dumped, "dump.toml")) == dumped, "dump -> parse -> dump changed the config");
  } catch (const ConfigError& error) {
    throw PropertyViolation(std::string("the dump of an accepted config does not load: ") + error.what());
  }
  return Outcome::Accepted;
}

inline Outcome checkObj(const std::uint8_t* d, std::size_t n) { return checkMesh(d, n, ".obj"); }
inline Outcome checkStl(const std::uint8_t* d, std::size_t n) { return checkMesh(d, n, ".stl"); }
inline Outcome checkPly(const std::uint8_t* d, std::size_t n) { return checkMesh(d, n, ".ply"); }

}  // namespace deepbin::fuzz
