// Building the grasp database: per-item seeded sampling on worker threads, FC90 over the
// whole database, the p_g mapping and the per-item order; parameter checks and the key.
#include "graspdb/grasp_database.hpp"

#include "graspdb/antipodal_sampler.hpp"
#include "common/hashing.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace deepbin {

void GraspSamplingParams::validate() const {
  quality.validate();
  std::ostringstream problem;
  if (max_grasps_per_item < 1) {
    problem << "GraspSamplingParams.max_grasps_per_item must be >= 1, got " << max_grasps_per_item;
  } else if (max_contact_draws_per_item < 1) {
    problem << "GraspSamplingParams.max_contact_draws_per_item must be >= 1, got " << max_contact_draws_per_item;
  } else if (!(min_width_m >= 0.0) || !std::isfinite(min_width_m)) {
    problem << "GraspSamplingParams.min_width_m must be >= 0 and finite, got " << min_width_m;
  } else if (!(duplicate_distance_m >= 0.0) || !std::isfinite(duplicate_distance_m)) {
    problem << "GraspSamplingParams.duplicate_distance_m must be >= 0 and finite, got " << duplicate_distance_m;
  } else if (!(duplicate_axis_weight_m_per_rad >= 0.0) || !std::isfinite(duplicate_axis_weight_m_per_rad)) {
    problem << "GraspSamplingParams.duplicate_axis_weight_m_per_rad must be >= 0 and finite, got "
            << duplicate_axis_weight_m_per_rad;
  } else if (!(min_ferrari_canny >= 0.0) || !std::isfinite(min_ferrari_canny)) {
    problem << "GraspSamplingParams.min_ferrari_canny must be >= 0 and finite, got " << min_ferrari_canny;
  }
  if (!problem.str().empty()) throw std::invalid_argument(problem.str());
}

double graspSuccessProbability(double ferrari_canny, double fc90) {
  if (!(fc90 > 0.0)) return 0.0;
  return 0.9 * std::min(std::max(ferrari_canny, 0.0), fc90) / fc90;
}

double percentile90(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const std::size_t rank = static_cast<std::size_t>(std::ceil(0.9 * static_cast<double>(values.size())));
  return values[std::max<std::size_t>(rank, 1) - 1];
}

std::uint64_t itemSeed(std::uint64_t seed, std::size_t item_index) {
  // splitmix64 of seed, then of (that ^ index): well-mixed, distinct per item.
  return splitmix64(splitmix64(seed) ^ static_cast<std::uint64_t>(item_index));
}

std::uint64_t graspDatabaseKey(const Catalog& catalog, const ParallelJawGripper& gripper,
                               const GraspSamplingParams& params) {
  Fnv1a64 h;
  h.integer(kGraspDatabaseFormatVersion);
  h.integer(catalog.hash());
  for (const double value : {gripper.max_opening_m, gripper.finger_width_m, gripper.finger_length_m,
                             gripper.finger_thickness_m, gripper.palm_width_m, gripper.palm_depth_m,
                             gripper.palm_height_m}) {
    h.real(value);
  }
  h.real(params.quality.friction_coefficient);
  h.integer(static_cast<std::uint64_t>(params.quality.cone_facets));
  h.real(params.quality.soft_contact_radius_m);
  h.integer(static_cast<std::uint64_t>(params.max_grasps_per_item));
  h.integer(static_cast<std::uint64_t>(params.max_contact_draws_per_item));
  h.real(params.min_width_m);
  h.real(params.duplicate_distance_m);
  h.real(params.duplicate_axis_weight_m_per_rad);
  h.real(params.min_ferrari_canny);
  h.integer(params.seed);
  return h.value();
}

GraspDatabase buildGraspDatabase(const Catalog& catalog, const ParallelJawGripper& gripper,
                                 const GraspSamplingParams& params, int threads) {
  params.validate();
  gripper.validate();
  GraspDatabase database;
  database.key = graspDatabaseKey(catalog, gripper, params);
  const std::size_t item_count = catalog.items.size();
  database.items.resize(item_count);

  std::vector<std::exception_ptr> failures(item_count);
  std::atomic<std::size_t> next_item{0};
  auto work = [&]() {
    for (std::size_t i = next_item++; i < item_count; i = next_item++) {
      try {
        std::mt19937_64 rng(itemSeed(params.seed, i));
        database.items[i] = sampleAntipodalGrasps(catalog.items[i], gripper, params, rng);
      } catch (...) {
        failures[i] = std::current_exception();
      }
    }
  };
  int workers = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  workers = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(workers), std::max<std::size_t>(item_count, 1)));
  std::vector<std::thread> pool;
  for (int w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (std::thread& thread : pool) thread.join();
  for (std::size_t i = 0; i < item_count; ++i) {
    if (!failures[i]) continue;
    try {
      std::rethrow_exception(failures[i]);
    } catch (const std::exception& error) {
      throw std::runtime_error("buildGraspDatabase: item " + std::to_string(i) + " '" + catalog.items[i].name +
                               "': " + error.what());
    }
  }

  std::vector<double> all_fc;
  for (const ItemGrasps& item : database.items)
    for (const Grasp& grasp : item.grasps) all_fc.push_back(grasp.ferrari_canny);
  database.fc90 = percentile90(std::move(all_fc));
  for (ItemGrasps& item : database.items) {
    for (Grasp& grasp : item.grasps) grasp.p_grasp = graspSuccessProbability(grasp.ferrari_canny, database.fc90);
    std::stable_sort(item.grasps.begin(), item.grasps.end(), [](const Grasp& a, const Grasp& b) {
      if (a.p_grasp != b.p_grasp) return a.p_grasp > b.p_grasp;
      return a.ferrari_canny > b.ferrari_canny;
    });
  }
  return database;
}

}  // namespace deepbin
