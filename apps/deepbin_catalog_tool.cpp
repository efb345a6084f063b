// deepbin_catalog_tool: lists a catalog (built in, or imported from --catalog DIR), one row
// per item (parts, mass and where it came from, extents, smallest width, whether it fits the
// crate and gripper and why not), the import warnings, the unusable objects with reasons, a summary.
#include "catalog/catalog.hpp"
#include "config/run_catalog.hpp"
#include "gripper/gripper.hpp"

#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <iostream>
#include <map>
#include <optional>
#include <string>
namespace {

struct CatalogToolOptions {
  std::string catalog_dir;
  deepbin::ImportOptions import;
  bool as_json = false;
  double crate_inner_size_m = 0.15;
  std::string config_path;
  // Given on the command line (they override the config file).
  bool scale_given = false, density_given = false, crate_size_given = false;
};

/// The command line into `options`; an exit code when the process must stop (--help, bad input).
std::optional<int> parseCommandLine(int argc, char** argv, CatalogToolOptions& options) {
  CLI::App app{"List the items of a deepbin catalog and the ones rejected by the fit limits"};
  app.add_option("--catalog", options.catalog_dir, "folder of meshes to import (default: the built-in catalog)");
  app.add_option("--scale", options.import.scale, "mesh units to metres when no URDF gives a scale")->check(CLI::PositiveNumber);
  app.add_option("--density", options.import.density_kg_m3, "density [kg/m^3] when no plausible URDF mass is given")
      ->check(CLI::PositiveNumber);
  app.add_option("--crate-size", options.crate_inner_size_m, "crate inner size [m]")->check(CLI::PositiveNumber);
  app.add_flag("--json", options.as_json, "print one JSON object instead of a table");
  app.add_option("--config", options.config_path, "the run's config file (TOML; default: every default): catalog options, "
                 "crate and gripper; --scale, --density and --crate-size override it when given");
  CLI11_PARSE(app, argc, argv);
  options.scale_given = app.count("--scale") > 0;
  options.density_given = app.count("--density") > 0;
  options.crate_size_given = app.count("--crate-size") > 0;
  return std::nullopt;
}

/// The config file with the command line's overrides; throws (file:line:column) when bad.
deepbin::RunConfig effectiveConfig(const CatalogToolOptions& options) {
  deepbin::RunConfig run_config = deepbin::loadRunConfigOrDefaults(options.config_path);
  if (options.scale_given) run_config.catalog.scale = options.import.scale;
  if (options.density_given) run_config.catalog.density_kg_m3 = options.import.density_kg_m3;
  if (options.crate_size_given) run_config.sim.crate.inner_size_m = options.crate_inner_size_m;
  return run_config;
}

/// Every importable item with its fit: what the listing shows.
struct CatalogListing {
  deepbin::Catalog imported;  // before the fit filter
  deepbin::Catalog catalog;   // after it
  double load_s = 0.0;
  std::size_t unusable = 0, too_large = 0, warning_count = 0;
  std::map<std::string, std::string> misfit;  // item name -> why it does not fit
  std::string source;
};

/// The catalog, loaded and fit-filtered like loadRunCatalog but in two steps, to report every
/// importable item with its fit.
CatalogListing loadListing(const CatalogToolOptions& options, const deepbin::RunConfig& run_config) {
  CatalogListing l;
  const auto start = std::chrono::steady_clock::now();
  l.imported = deepbin::loadCatalog(options.catalog_dir, run_config.catalog);
  l.load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  l.catalog = l.imported;
  l.unusable = l.catalog.rejected.size();
  deepbin::rejectItemsThatDoNotFit(l.catalog, deepbin::runFitLimits(run_config));
  l.too_large = l.catalog.rejected.size() - l.unusable;
  for (std::size_t i = l.unusable; i < l.catalog.rejected.size(); ++i) {
    l.misfit[l.catalog.rejected[i].name] = l.catalog.rejected[i].reason;
  }
  for (const auto& item : l.imported.items) l.warning_count += item.warnings.size();
  l.source = options.catalog_dir.empty() ? "builtin" : options.catalog_dir;
  return l;
}

/// The listing as one JSON object.
void printJson(const CatalogListing& l) {
  const deepbin::Catalog& imported = l.imported;
  const deepbin::Catalog& catalog = l.catalog;
  const std::map<std::string, std::string>& misfit = l.misfit;
  nlohmann::json out;
  out["catalog"] = l.source;
  out["hash"] = fmt::format("{:016x}", catalog.hash());
  out["import_hash"] = fmt::format("{:016x}", imported.hash());
  out["load_s"] = l.load_s;
  out["items"] = nlohmann::json::array();
  for (const auto& item : imported.items) {
    const Eigen::Vector3d extents = item.bounds().sizes();
    const auto reason = misfit.find(item.name);
    out["items"].push_back({{"name", item.name},
                            {"category", item.category},
                            {"source", item.source},
                            {"parts", item.parts.size()},
                            {"mass_kg", item.mass.mass_kg},
                            {"mass_source", item.mass_source},
                            {"volume_m3", item.mass.volume_m3},
                            {"extents_m", {extents.x(), extents.y(), extents.z()}},
                            {"min_width_m", deepbin::minimumWidth(item)},
                            {"friction", item.friction},
                            {"fits", reason == misfit.end()},
                            {"does_not_fit_because", reason == misfit.end() ? "" : reason->second},
                            {"warnings", item.warnings}});
  }
  out["rejected"] = nlohmann::json::array();
  for (std::size_t i = 0; i < l.unusable; ++i) {
    out["rejected"].push_back({{"name", catalog.rejected[i].name}, {"reason", catalog.rejected[i].reason}});
  }
  out["summary"] = {{"items", imported.items.size()},
                    {"usable", catalog.items.size()},
                    {"rejected_unusable", l.unusable},
                    {"rejected_do_not_fit", l.too_large},
                    {"warnings", l.warning_count}};
  std::cout << out.dump(2) << "\n";
}

/// The listing as a table, the warnings, the unusable objects and a summary line.
void printTable(const CatalogListing& l) {
  const deepbin::Catalog& imported = l.imported;
  const deepbin::Catalog& catalog = l.catalog;
  const std::map<std::string, std::string>& misfit = l.misfit;
  fmt::print("{:<28} {:<10} {:>5} {:>8} {:<18}  {:<22} {:>9}  {}\n", "name", "category", "parts", "mass_g",
             "mass_from", "extents_cm", "minwid_cm", "fits");
  for (const auto& item : imported.items) {
    const Eigen::Vector3d e = item.bounds().sizes() * 100.0;
    const auto reason = misfit.find(item.name);
    fmt::print("{:<28} {:<10} {:>5} {:>8.1f} {:<18}  {:>6.2f} x {:>5.2f} x {:>5.2f} {:>9.2f}  {}\n", item.name,
               item.category, item.parts.size(), item.mass.mass_kg * 1000.0, item.mass_source, e.x(), e.y(), e.z(),
               deepbin::minimumWidth(item) * 100.0, reason == misfit.end() ? "fits" : "no: " + reason->second);
  }
  for (const auto& item : imported.items) {
    for (const auto& warning : item.warnings) fmt::print("WARNING {}\n", warning);
  }
  for (std::size_t i = 0; i < l.unusable; ++i) {
    fmt::print("REJECTED {}: {}\n", catalog.rejected[i].name, catalog.rejected[i].reason);
  }
  fmt::print("summary: catalog {} : {} usable items, {} rejected ({} unusable, {} do not fit), {} warnings, "
             "hash {:016x}, loaded in {:.2f} s\n",
             l.source, catalog.items.size(), catalog.rejected.size(), l.unusable, l.too_large, l.warning_count,
             catalog.hash(), l.load_s);
}

}  // namespace

int main(int argc, char** argv) {
  CatalogToolOptions options;
  if (const std::optional<int> exit_code = parseCommandLine(argc, argv, options)) return *exit_code;
  // A bad config file stops us before anything starts: its error (file:line:column) and exit code 2.
  deepbin::RunConfig run_config;
  try {
    run_config = effectiveConfig(options);
  } catch (const std::exception& e) {
    std::cerr << "deepbin_catalog_tool: " << e.what() << "\n";
    return 2;
  }

  try {
    const CatalogListing listing = loadListing(options, run_config);
    if (options.as_json) {
      printJson(listing);
    } else {
      printTable(listing);
    }
  } catch (const std::exception& error) {
    std::cerr << "deepbin_catalog_tool: " << error.what() << "\n";
    return 1;
  }
  return 0;
}
