// Importing items from mesh files (assimp: OBJ, STL, PLY, ...) and folders of them: which
// files are items (URDFs, SDFs, Gazebo model folders, meshes no URDF or SDF references), their
// names, and a plain mesh's item (convex parts via qhull, mass from density).
#include "catalog/catalog.hpp"

#include "catalog/mesh_loading.hpp"
#include "catalog/urdf_import.hpp"

#include <tinyxml2.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace deepbin {
namespace {

using detail::fail;
using detail::lowercaseExtension;

fs::path canonicalOrSelf(const fs::path& path) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(path, ec);
  return ec ? path.lexically_normal() : canonical;
}

bool robotReferences(const UrdfRobot& robot, const fs::path& mesh_file) {
  const auto files = referencedMeshFiles(robot);
  return std::find(files.begin(), files.end(), canonicalOrSelf(mesh_file)) != files.end();
}

/// The URDF beside `mesh_file`: same stem first, else the first .urdf in the folder that
/// references it. Unreadable URDFs other than the same-stem one are skipped.
std::optional<UrdfRobot> findUrdfBeside(const fs::path& mesh_file) {
  fs::path same_stem = mesh_file;
  same_stem.replace_extension(".urdf");
  if (fs::is_regular_file(same_stem)) return readUrdf(same_stem);
  std::vector<fs::path> candidates;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(mesh_file.parent_path().empty() ? "." : mesh_file.parent_path(), ec)) {
    if (entry.is_regular_file() && lowercaseExtension(entry.path()) == ".urdf") candidates.push_back(entry.path());
  }
  std::sort(candidates.begin(), candidates.end());
  for (const auto& urdf : candidates) {
    try {
      UrdfRobot robot = readUrdf(urdf);
      if (robotReferences(robot, mesh_file)) return robot;
    } catch (const CatalogError&) {
      // not ours to report: it does not (readably) name this mesh
    }
  }
  return std::nullopt;
}

/// A plain mesh as an item: each object's hull a convex part, mass from the density, or
/// `mass_kg` when given (the same-stem URDF that does not reference the mesh).
ItemModel importMeshOnly(const fs::path& mesh_file, const std::string& name, const ImportOptions& options,
                         const std::optional<UrdfRobot>& urdf) {
  const std::vector<detail::MeshObject> objects =
      detail::loadMeshObjects(mesh_file, Eigen::Vector3d::Constant(options.scale), options);
  detail::requireManifoldIfSingle(mesh_file, objects, options);
  ItemModel item;
  item.name = mesh_file.stem().string();
  item.category = "imported";
  item.source = mesh_file.string();
  item.parts = detail::convexPartsOf(mesh_file, objects);
  for (const auto& object : objects) item.visual_mesh.append(object.mesh);
  std::vector<MassProperties> part_masses;
  for (const auto& part : item.parts) part_masses.push_back(massPropertiesOfClosedMesh(part.hull.surface(), options.density_kg_m3));
  MassProperties mass = combined(part_masses);
  item.mass_source = "density";
  item.color_rgb = detail::colorFromName(item.name);
  if (urdf) {
    const std::optional<double> urdf_mass = plausibleUrdfMass(*urdf, mass.volume_m3, options, name, item.warnings);
    if (urdf_mass) {
      mass = withMass(mass, *urdf_mass);
      item.mass_source = "urdf";
    } else if (!item.warnings.empty()) {
      item.mass_source = "density (fallback)";
    }
    for (const auto& link : urdf->links) {
      if (link.lateral_friction && item.friction < 0.0) item.friction = *link.lateral_friction;
    }
    bool colored = false;
    for (const auto& link : urdf->links) {
      for (const auto& visual : link.visuals) {
        if (!colored && visual.color_rgb) {
          item.color_rgb = *visual.color_rgb;
          colored = true;
        }
      }
    }
  }
  recenterOnCenterOfMass(item, mass);
  item.name = name;
  return item;
}

void validateOptions(const fs::path& file, const ImportOptions& options) {
  if (!(options.scale > 0.0) || !std::isfinite(options.scale)) {
    fail(file, "ImportOptions.scale must be positive, got " + std::to_string(options.scale));
  }
  if (!(options.density_kg_m3 > 0.0) || !std::isfinite(options.density_kg_m3)) {
    fail(file, "ImportOptions.density_kg_m3 must be positive, got " + std::to_string(options.density_kg_m3));
  }
}

/// The URDF a Gazebo model.config names (<sdf> elements; the first ending in .urdf), else the
/// first SDF it names, or empty when it names nothing.
fs::path modelConfigTarget(const fs::path& config, bool& is_sdf) {
  is_sdf = false;
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(config.string().c_str()) != tinyxml2::XML_SUCCESS || !doc.RootElement()) return {};
  fs::path sdf;
  for (const auto* e = doc.RootElement()->FirstChildElement("sdf"); e; e = e->NextSiblingElement("sdf")) {
    if (!e->GetText()) continue;
    std::string text = e->GetText();
    text.erase(0, text.find_first_not_of(" \t\r\n"));
    text.erase(text.find_last_not_of(" \t\r\n") + 1);
    const fs::path target = config.parent_path() / text;
    if (lowercaseExtension(target) == ".urdf") return target;
    if (sdf.empty()) sdf = target;
  }
  is_sdf = !sdf.empty();
  return sdf;
}

bool isInside(const fs::path& file, const fs::path& folder) {
  const auto rel = file.lexically_relative(folder);
  return !rel.empty() && *rel.begin() != "..";
}

bool hasGeometry(const UrdfRobot& robot) {
  return std::any_of(robot.links.begin(), robot.links.end(),
                     [](const UrdfLink& link) { return !link.visuals.empty() || !link.collisions.empty(); });
}

/// One object of a catalog folder, before it is imported.
struct Entry {
  fs::path sort_key;       // the file (or model folder) whose path orders and names it
  enum class Kind { Mesh, Urdf, Sdf } kind = Kind::Mesh;
  fs::path file;           // the mesh, URDF or SDF
  std::optional<UrdfRobot> robot;
  std::string read_error;  // a URDF or SDF that could not be read
};

/// The files of a catalog folder (recursively), each list sorted.
struct FolderFiles {
  std::vector<fs::path> meshes, urdfs, sdfs, model_configs;
};

FolderFiles listCatalogFolder(const fs::path& dir) {
  if (!fs::exists(dir)) throw CatalogError("catalog folder " + dir.string() + " does not exist");
  if (!fs::is_directory(dir)) throw CatalogError("catalog folder " + dir.string() + " is not a folder");
  FolderFiles files;
  for (const auto& entry : fs::recursive_directory_iterator(dir, fs::directory_options::follow_directory_symlink)) {
    if (!entry.is_regular_file()) continue;
    const std::string ext = lowercaseExtension(entry.path());
    if (detail::meshExtensions().count(ext)) files.meshes.push_back(entry.path());
    if (ext == ".urdf") files.urdfs.push_back(entry.path());
    if (ext == ".sdf") files.sdfs.push_back(entry.path());
    if (entry.path().filename() == "model.config") files.model_configs.push_back(entry.path());
  }
  if (files.meshes.empty() && files.urdfs.empty() && files.sdfs.empty()) {
    throw CatalogError("catalog folder " + dir.string() + " holds no mesh file (.obj, .stl, .ply, ...), no URDF and no SDF");
  }
  std::sort(files.meshes.begin(), files.meshes.end());
  std::sort(files.urdfs.begin(), files.urdfs.end());
  std::sort(files.sdfs.begin(), files.sdfs.end());
  std::sort(files.model_configs.begin(), files.model_configs.end());
  return files;
}

/// What a catalog folder's files make items of, in name order: Gazebo model folders (their
/// model.config's URDF or SDF), URDFs and SDFs outside them, then the meshes no URDF or SDF
/// claims (a geometry-less URDF beside a mesh of its stem gives that mesh's mass, friction,
/// colour).
class CatalogEntries {
 public:
  explicit CatalogEntries(const FolderFiles& files) : files_(files) {}

  std::vector<Entry> collect() {
    addModelsAndUrdfs();
    readModelFiles();
    attachGeometrylessUrdfs();
    addUnclaimedMeshes();
    std::stable_sort(entries_.begin(), entries_.end(), [](const Entry& a, const Entry& b) { return a.sort_key < b.sort_key; });
    return std::move(entries_);
  }

 private:
  bool inModel(const fs::path& file) const {
    return std::any_of(model_folders_.begin(), model_folders_.end(), [&](const fs::path& f) { return isInside(file, f); });
  }

  void addModelsAndUrdfs() {
    for (const auto& config : files_.model_configs) {
      bool is_sdf = false;
      const fs::path target = modelConfigTarget(config, is_sdf);
      if (target.empty()) continue;  // names nothing: the folder's files import as usual
      model_folders_.push_back(config.parent_path());
      Entry entry;
      entry.sort_key = config.parent_path();
      entry.file = target;
      entry.kind = is_sdf ? Entry::Kind::Sdf : Entry::Kind::Urdf;
      entries_.push_back(std::move(entry));
    }
    for (const auto* list : {&files_.urdfs, &files_.sdfs}) {
      for (const auto& file : *list) {
        if (inModel(file)) continue;
        Entry entry;
        entry.sort_key = file;
        entry.file = file;
        entry.kind = list == &files_.sdfs ? Entry::Kind::Sdf : Entry::Kind::Urdf;
        entries_.push_back(std::move(entry));
      }
    }
  }

  // Reads every URDF and SDF; the meshes they reference, as visual or collision (or, when
  // unreadable, name in their text) are not items of their own.
  void readModelFiles() {
    for (auto& entry : entries_) {
      if (entry.kind == Entry::Kind::Mesh) continue;
      try {
        entry.robot = entry.kind == Entry::Kind::Sdf ? readSdf(entry.file) : readUrdf(entry.file);
        for (const auto& mesh : referencedMeshFiles(*entry.robot)) claimed_.insert(mesh);
      } catch (const CatalogError& error) {
        entry.read_error = error.what();
        std::ifstream in(entry.file);
        const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        for (const auto& mesh : files_.meshes) {
          if (mesh.parent_path() == entry.file.parent_path() && text.find(mesh.filename().string()) != std::string::npos) {
            claimed_.insert(canonicalOrSelf(mesh));
          }
        }
      }
    }
  }

  // A URDF with no geometry at all beside a mesh of the same stem (the old "URDF beside the
  // mesh" that only gives mass, friction and colour) belongs to that mesh's item.
  void attachGeometrylessUrdfs() {
    for (auto it = entries_.begin(); it != entries_.end();) {
      bool attached = false;
      if (it->kind == Entry::Kind::Urdf && it->robot && it->sort_key == it->file && !hasGeometry(*it->robot)) {
        for (const auto& mesh : files_.meshes) {
          if (mesh.parent_path() == it->file.parent_path() && mesh.stem() == it->file.stem() && !inModel(mesh) &&
              !claimed_.count(canonicalOrSelf(mesh)) && !beside_.count(mesh)) {
            beside_.emplace(mesh, *it->robot);
            attached = true;
            break;
          }
        }
      }
      it = attached ? entries_.erase(it) : std::next(it);
    }
  }

  void addUnclaimedMeshes() {
    for (const auto& mesh : files_.meshes) {
      if (inModel(mesh) || claimed_.count(canonicalOrSelf(mesh))) continue;
      Entry entry;
      entry.sort_key = mesh;
      entry.file = mesh;
      entry.kind = Entry::Kind::Mesh;
      if (beside_.count(mesh)) entry.robot = beside_.at(mesh);
      entries_.push_back(std::move(entry));
    }
  }

  const FolderFiles& files_;
  std::vector<Entry> entries_;
  std::vector<fs::path> model_folders_;  // everything below one is that model's
  std::set<fs::path> claimed_;           // meshes a URDF or SDF references
  std::map<fs::path, UrdfRobot> beside_;  // mesh file -> its geometry-less URDF
};

/// The item name of `entry`: the folder's name + the path inside it without extension,
/// "NNN/NNN" collapsed to "NNN"; a repeated name gets the file's extension.
std::string itemName(const Entry& entry, const fs::path& dir, const std::string& prefix, std::set<std::string>& used_names) {
  fs::path relative = entry.sort_key.lexically_relative(dir);
  if (entry.kind == Entry::Kind::Mesh || entry.sort_key == entry.file) relative.replace_extension();
  if (relative.has_parent_path() && relative.parent_path().filename() == relative.filename()) {
    relative = relative.parent_path();
  }
  std::string name = prefix.empty() ? relative.generic_string() : prefix + "/" + relative.generic_string();
  if (used_names.count(name)) name += lowercaseExtension(entry.file);
  used_names.insert(name);
  return name;
}

/// The item of `entry` into catalog.items, or its error into catalog.rejected.
void importEntry(Entry& entry, const std::string& name, const ImportOptions& options, Catalog& catalog) {
  try {
    if (entry.kind == Entry::Kind::Sdf || entry.kind == Entry::Kind::Urdf) {
      if (!entry.read_error.empty()) throw CatalogError(entry.read_error);
      if (!entry.robot) entry.robot = entry.kind == Entry::Kind::Sdf ? readSdf(entry.file) : readUrdf(entry.file);
      catalog.items.push_back(buildUrdfItem(*entry.robot, name, options));
    } else {
      validateOptions(entry.file, options);
      catalog.items.push_back(importMeshOnly(entry.file, name, options, entry.robot));
    }
  } catch (const CatalogError& error) {
    catalog.rejected.push_back({name, error.what()});
  } catch (const GeometryError& error) {
    catalog.rejected.push_back({name, entry.file.string() + ": " + error.what()});
  }
}

}  // namespace

const char* toString(MassFrom from) { return from == MassFrom::Urdf ? "urdf" : "density"; }

MassFrom parseMassFrom(const std::string& text) {
  if (text == "urdf") return MassFrom::Urdf;
  if (text == "density") return MassFrom::Density;
  throw std::invalid_argument("mass_from must be \"urdf\" or \"density\", got \"" + text + "\"");
}

ItemModel importItem(const fs::path& mesh_file, const ImportOptions& options) {
  if (!fs::exists(mesh_file)) fail(mesh_file, "mesh file does not exist");
  validateOptions(mesh_file, options);
  std::optional<UrdfRobot> urdf = findUrdfBeside(mesh_file);
  if (urdf && robotReferences(*urdf, mesh_file)) {
    return buildUrdfItem(*urdf, mesh_file.stem().string(), options);
  }
  return importMeshOnly(mesh_file, mesh_file.stem().string(), options, urdf);
}

Catalog importCatalogDir(const fs::path& dir, const ImportOptions& options) {
  const FolderFiles files = listCatalogFolder(dir);
  std::vector<Entry> entries = CatalogEntries(files).collect();
  const fs::path normal_dir = dir.lexically_normal();
  const std::string prefix = (normal_dir.has_filename() ? normal_dir : normal_dir.parent_path()).filename().string();
  Catalog catalog;
  std::set<std::string> used_names;
  for (auto& entry : entries) importEntry(entry, itemName(entry, dir, prefix, used_names), options, catalog);
  return catalog;
}

}  // namespace deepbin
