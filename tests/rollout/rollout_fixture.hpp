// The small rollout setup the rollout and policy tests share: one built-in item per category,
// 30 grasps per item, 5 items per episode (built once per test program).
#pragma once

#include "graspdb/grasp_database.hpp"
#include "rollout/rollout_setup.hpp"

namespace deepbin::testing {

struct RolloutFixture {
  Catalog catalog;
  GraspDatabase database;
  RolloutSetup setup;
  RolloutFixture() {
    const Catalog all = builtinCatalog();
    for (std::size_t i = 0; i < all.items.size(); i += 8) catalog.items.push_back(all.items[i]);  // one per category
    GraspSamplingParams sampling;
    sampling.max_grasps_per_item = 30;
    database = buildGraspDatabase(catalog, setup.gripper, sampling, 1);
    setup.catalog = &catalog;
    setup.database = &database;
    setup.sim.items_per_episode = 5;
  }
};

inline const RolloutFixture& rolloutFixture() {
  static const RolloutFixture fixture;
  return fixture;
}

}  // namespace deepbin::testing
