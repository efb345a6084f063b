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

int main(int argc, char** argv) {
  CLI::App app{"List the items of a deepbin catalog and the ones rejected by the fit limits"};
  std::string catalog_dir;
  deepbin::ImportOptions options;
  bool as_json = false;
  double crate_inner_size_m = 0.15;
  app.add_option("--catalog", catalog_dir, "folder of meshes to import (default: the built-in catalog)");
  app.add_option("--scale", options.scale, "mesh units to metres when no URDF gives a scale")->check(CLI::PositiveNumber);
  app.add_option("--density", options.density_kg_m3, "density [kg/m^3] when no plausible URDF mass is given")
      ->check(CLI::PositiveNumber);
  app.add_option("--crate-size", crate_inner_size_m, "crate inner size [m]")->check(CLI::PositiveNumber);
  app.add_flag("--json", as_json, "print one JSON object instead of a table");
  std::string config_path;
  app.add_option("--config", config_path, "the run's config file (TOML; default: every default): catalog options, "
                 "crate and gripper; --scale, --density and --crate-size override it when given");
  CLI11_PARSE(app, argc, argv);
  // A bad config file stops us before anything starts: its error (file:line:column) and exit code 2.
  deepbin::RunConfig run_config;
  try {
    run_config = deepbin::loadRunConfigOrDefaults(config_path);
    if (app.count("--scale")) run_config.catalog.scale = options.scale;
    if (app.count("--density")) run_config.catalog.density_kg_m3 = options.density_kg_m3;
    if (app.count("--crate-size")) run_config.sim.crate.inner_size_m = crate_inner_size_m;
  } catch (const std::exception& e) {
    std::cerr << "deepbin_catalog_tool: " << e.what() << "\n";
    return 2;
  }

  try {
    const auto start = std::chrono::steady_clock::now();
    // loadRunCatalog in two steps, to report every importable item with its fit.
    const deepbin::Catalog imported = deepbin::loadCatalog(catalog_dir, run_config.catalog);
    const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    deepbin::Catalog catalog = imported;
    const std::size_t unusable = catalog.rejected.size();
    deepbin::rejectItemsThatDoNotFit(catalog, deepbin::runFitLimits(run_config));
    const std::size_t too_large = catalog.rejected.size() - unusable;
    std::map<std::string, std::string> misfit;  // item name -> why it does not fit
    for (std::size_t i = unusable; i < catalog.rejected.size(); ++i) {
      misfit[catalog.rejected[i].name] = catalog.rejected[i].reason;
    }
    std::size_t warning_count = 0;
    for (const auto& item : imported.items) warning_count += item.warnings.size();
    const std::string source = catalog_dir.empty() ? "builtin" : catalog_dir;

    if (as_json) {
      nlohmann::json out;
      out["catalog"] = source;
      out["hash"] = fmt::format("{:016x}", catalog.hash());
      out["import_hash"] = fmt::format("{:016x}", imported.hash());
      out["load_s"] = load_s;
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
      for (std::size_t i = 0; i < unusable; ++i) {
        out["rejected"].push_back({{"name", catalog.rejected[i].name}, {"reason", catalog.rejected[i].reason}});
      }
      out["summary"] = {{"items", imported.items.size()},
                        {"usable", catalog.items.size()},
                        {"rejected_unusable", unusable},
                        {"rejected_do_not_fit", too_large},
                        {"warnings", warning_count}};
      std::cout << out.dump(2) << "\n";
    } else {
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
      for (std::size_t i = 0; i < unusable; ++i) {
        fmt::print("REJECTED {}: {}\n", catalog.rejected[i].name, catalog.rejected[i].reason);
      }
      fmt::print("summary: catalog {} : {} usable items, {} rejected ({} unusable, {} do not fit), {} warnings, "
                 "hash {:016x}, loaded in {:.2f} s\n",
                 source, catalog.items.size(), catalog.rejected.size(), unusable, too_large, warning_count,
                 catalog.hash(), load_s);
    }
  } catch (const std::exception& error) {
    std::cerr << "deepbin_catalog_tool: " << error.what() << "\n";
    return 1;
  }
  return 0;
}
