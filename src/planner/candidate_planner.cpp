// The multi-pass candidate search of seed §3.3.2 and the exhaustive search, with the sweep
// check or (check.mode seed_code) the seed's own checker.
#include "planner/candidate_planner.hpp"
#include "common/hashing.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

namespace deepbin {
namespace {

std::uint64_t bitsOf(double value) {
  if (value == 0.0) value = 0.0;  // -0 and +0 hash alike
  std::uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  return bits;
}

Candidate makeCandidate(const ItemPose& pose, std::size_t slot, int grasp_index, const PlacedGrasp& g, int pass) {
  Candidate c;
  c.action = toGraspAction(g, pose.item_id);
  c.grasp_index = grasp_index;
  c.slot = static_cast<int>(slot);
  c.search_pass = pass;
  return c;
}

}  // namespace

/// Per-item search bookkeeping within one plan() call. A "grasp" of the search is one
/// database grasp with all its gripper poses (top-down, then tilted): trying it places and
/// checks its poses in order until one is free. Poses are placed only when tried: the
/// heuristic search tries a few dozen of the ~1 000 usable grasps of a pile.
struct CandidatePlanner::ItemSearch {
  std::size_t slot = 0;
  std::vector<int> grasp_indices;  // database indices of the item's usable grasps (decreasing p_g)
  std::vector<bool> tried;         // per usable grasp
  std::size_t grasps() const { return grasp_indices.size(); }
};

void PlannerConfig::validate() const {
  auto fail = [](const char* field, const auto& value, const char* requirement) {
    std::ostringstream message;
    message << "PlannerConfig." << field << " " << requirement << ", got " << value;
    throw std::invalid_argument(message.str());
  };
  if (!(max_axis_tilt_rad >= 0.0) || !(max_axis_tilt_rad <= M_PI_2)) {
    fail("max_axis_tilt_rad", max_axis_tilt_rad, "must be in [0, pi/2]");
  }
  if (!(max_approach_tilt_deg >= 0.0) || !(max_approach_tilt_deg <= 80.0)) {
    fail("max_approach_tilt_deg", max_approach_tilt_deg, "must be in [0, 80]");
  }
  if (approach_tilt_levels < 1 || approach_tilt_levels > 16) fail("approach_tilt_levels", approach_tilt_levels, "must be in 1 .. 16");
  if (push_items < 0) fail("push_items", push_items, "must be >= 0");
  if (pushes_per_item < 1) fail("pushes_per_item", pushes_per_item, "must be >= 1");
  if (push_compass_directions < 0 || push_compass_directions > 64) {
    fail("push_compass_directions", push_compass_directions, "must be in 0 .. 64");
  }
  if (!(push_length_m > 0.0) || !(push_length_m <= 0.5)) fail("push_length_m", push_length_m, "must be in (0, 0.5]");
  if (!(push_gap_m >= 0.0) || !(push_gap_m <= 0.05)) fail("push_gap_m", push_gap_m, "must be in [0, 0.05]");
  if (!(push_height_fraction >= 0.0) || !(push_height_fraction <= 1.0)) {
    fail("push_height_fraction", push_height_fraction, "must be in [0, 1]");
  }
  if (!(push_max_height_fraction >= push_height_fraction) || !(push_max_height_fraction <= 1.0)) {
    fail("push_max_height_fraction", push_max_height_fraction, "must be in [push_height_fraction, 1]");
  }
  if (!(push_descent_clearance_m > 0.0) || !(push_descent_clearance_m <= 0.02)) {
    fail("push_descent_clearance_m", push_descent_clearance_m, "must be in (0, 0.02]");
  }
  if (min_candidates < 0) fail("min_candidates", min_candidates, "must be >= 0");
  if (fully_searched_items < 0) fail("fully_searched_items", fully_searched_items, "must be >= 0");
  if (unlikely_rounds < 0) fail("unlikely_rounds", unlikely_rounds, "must be >= 0");
  for (int rank : sampled_ranks) {
    if (rank < 0) fail("sampled_ranks", rank, "entries must be >= 0");
  }
  check.validate();
}

CandidatePlanner::CandidatePlanner(const Catalog& catalog, const GraspDatabase& database,
                                   const ParallelJawGripper& gripper, const CrateConfig& crate,
                                   const PlannerConfig& config)
    : database_(database), config_(config), checker_(catalog, gripper, crate, config.check) {
  config_.validate();
  if (config_.check.mode == CheckMode::SeedCode) {
    seed_checker_ = std::make_unique<SeedCodeChecker>(catalog, gripper, config_.check.fingertip_below_center_m);
  }
  item_points_.reserve(catalog.items.size());
  for (const ItemModel& item : catalog.items) {
    std::vector<Eigen::Vector3d> points;
    for (const ItemPart& part : item.parts) points.insert(points.end(), part.hull.vertices.begin(), part.hull.vertices.end());
    item_points_.push_back(std::move(points));
  }
  if (database_.items.size() != catalog.items.size()) {
    std::ostringstream message;
    message << "CandidatePlanner: grasp database has " << database_.items.size() << " items, catalog has "
            << catalog.items.size() << " (database built for another catalog?)";
    throw std::invalid_argument(message.str());
  }
  for (std::size_t i = 0; i < database_.items.size(); ++i) {
    const auto& grasps = database_.items[i].grasps;
    for (std::size_t g = 0; g < grasps.size(); ++g) {
      const Grasp& grasp = grasps[g];
      if (!(grasp.p_grasp >= 0.0 && grasp.p_grasp <= 1.0) || !std::isfinite(grasp.width_m) ||
          !grasp.center_m.allFinite() || !grasp.axis.allFinite() || grasp.axis.norm() < 1e-9) {
        std::ostringstream message;
        message << "CandidatePlanner: grasp database item " << i << " ('" << catalog.items[i].name << "') grasp "
                << g << " is malformed (p_grasp " << grasp.p_grasp << ", width_m " << grasp.width_m << ")";
        throw std::invalid_argument(message.str());
      }
      if (g > 0 && grasp.p_grasp > grasps[g - 1].p_grasp) {
        std::ostringstream message;
        message << "CandidatePlanner: grasp database item " << i << " ('" << catalog.items[i].name
                << "') is not sorted by decreasing p_grasp at grasp " << g << " (" << grasps[g - 1].p_grasp
                << " then " << grasp.p_grasp << ")";
        throw std::invalid_argument(message.str());
      }
    }
  }
}

const ItemGrasps& CandidatePlanner::graspsOf(int item_id) const {
  if (item_id < 0 || static_cast<std::size_t>(item_id) >= database_.items.size()) {
    std::ostringstream message;
    message << "CandidatePlanner: item_id " << item_id << " outside the grasp database [0, "
            << database_.items.size() << ")";
    throw std::invalid_argument(message.str());
  }
  return database_.items[static_cast<std::size_t>(item_id)];
}

bool CandidatePlanner::hasPose(const Grasp& grasp, const ItemPose& pose) const {
  if (seed_checker_) return true;  // the seed has no top-down filter
  return hasGraspPose(grasp, pose, config_.max_axis_tilt_rad, config_.max_approach_tilt_deg * M_PI / 180.0,
                      config_.approach_tilt_levels);
}

void CandidatePlanner::appendPoses(const Grasp& grasp, const ItemPose& pose, std::vector<PlacedGrasp>& out) const {
  if (seed_checker_) {
    out.push_back(seedCodePlacedGrasp(grasp, pose, config_.max_axis_tilt_rad));
    return;
  }
  if (auto top_down = toTopDownGrasp(grasp, pose, config_.max_axis_tilt_rad)) out.push_back(*top_down);
  appendTiltedGrasps(grasp, pose, config_.max_approach_tilt_deg * M_PI / 180.0, config_.approach_tilt_levels,
                     config_.max_axis_tilt_rad, out);
}

std::vector<std::pair<int, PlacedGrasp>> CandidatePlanner::usableGrasps(const ItemPose& pose) const {
  const ItemGrasps& item = graspsOf(pose.item_id);
  std::vector<std::pair<int, PlacedGrasp>> usable;
  std::vector<PlacedGrasp> poses;
  for (std::size_t g = 0; g < item.grasps.size(); ++g) {
    poses.clear();
    appendPoses(item.grasps[g], pose, poses);
    for (const PlacedGrasp& placed : poses) usable.emplace_back(static_cast<int>(g), placed);
  }
  return usable;
}

std::vector<std::size_t> CandidatePlanner::slotsByHeight(const PileState& state) {
  std::vector<std::size_t> slots(state.items.size());
  for (std::size_t i = 0; i < slots.size(); ++i) slots[i] = i;
  std::stable_sort(slots.begin(), slots.end(), [&](std::size_t a, std::size_t b) {
    return state.items[a].position_m.z() > state.items[b].position_m.z();
  });
  return slots;
}

std::uint64_t CandidatePlanner::stateSeed(const PileState& state, std::uint64_t salt) {
  std::uint64_t h = splitmix64(salt ^ 0x6465657062696eULL);
  auto mix = [&h](std::uint64_t v) { h = splitmix64(h ^ v); };
  mix(static_cast<std::uint64_t>(state.episode_id));
  mix(static_cast<std::uint64_t>(static_cast<std::int64_t>(state.step_index)));
  for (const ItemPose& pose : state.items) {
    mix(static_cast<std::uint64_t>(static_cast<std::int64_t>(pose.item_id)));
    for (int k = 0; k < 3; ++k) mix(bitsOf(pose.position_m[k]));
    for (int k = 0; k < 4; ++k) mix(bitsOf(pose.orientation.coeffs()[k]));
  }
  return h;
}

std::vector<CandidatePlanner::ItemSearch> CandidatePlanner::itemSearches(const PileState& state) const {
  std::vector<ItemSearch> items;
  const std::vector<std::size_t> order = slotsByHeight(state);
  items.reserve(order.size());
  for (std::size_t slot : order) {
    ItemSearch& item = items.emplace_back();
    item.slot = slot;
    const std::vector<Grasp>& grasps = graspsOf(state.items[slot].item_id).grasps;
    for (std::size_t g = 0; g < grasps.size(); ++g) {
      if (hasPose(grasps[g], state.items[slot])) item.grasp_indices.push_back(static_cast<int>(g));
    }
    item.tried.assign(item.grasps(), false);
  }
  return items;
}

bool CandidatePlanner::tryGrasp(const PileState& state, ItemSearch& item, std::size_t k, int pass,
                                std::vector<Candidate>& candidates) {
  item.tried[k] = true;
  const ItemPose& pose = state.items[item.slot];
  const int grasp_index = item.grasp_indices[k];
  const Grasp& grasp = graspsOf(pose.item_id).grasps[static_cast<std::size_t>(grasp_index)];
  pose_scratch_.clear();
  appendPoses(grasp, pose, pose_scratch_);
  for (const PlacedGrasp& placed : pose_scratch_) {
    const bool free = seed_checker_ ? seed_checker_->isFree(item.slot, grasp) : checker_.isFree(item.slot, placed);
    if (!free) continue;
    candidates.push_back(makeCandidate(pose, item.slot, grasp_index, placed, pass));
    return true;
  }
  return false;
}

std::vector<CandidatePlanner::ItemSearch*> CandidatePlanner::firstPass(const PileState& state, std::vector<ItemSearch>& items,
                                                                        std::vector<Candidate>& candidates) {
  // The top items over all their grasps, the others at the sampled ranks; returns the
  // items left without a candidate (the "unlikely" list).
  std::vector<ItemSearch*> unlikely;
  for (std::size_t rank_in_height = 0; rank_in_height < items.size(); ++rank_in_height) {
    ItemSearch& item = items[rank_in_height];
    bool found = false;
    if (rank_in_height < static_cast<std::size_t>(config_.fully_searched_items)) {
      for (std::size_t k = 0; k < item.grasps() && !found; ++k) found = tryGrasp(state, item, k, 1, candidates);
      continue;
    }
    for (int rank : config_.sampled_ranks) {
      std::size_t k = static_cast<std::size_t>(rank);
      if (seed_checker_) {
        if (item.grasps() == 0) break;  // the seed's modulo would divide by zero here
        k %= item.grasps();             // wraps; a repeated grasp is checked again
      } else {
        if (k >= item.grasps()) continue;  // no such grasp
        if (item.tried[k]) continue;       // repeated rank
      }
      if ((found = tryGrasp(state, item, k, 1, candidates))) break;
    }
    if (!found) unlikely.push_back(&item);
  }
  return unlikely;
}

void CandidatePlanner::unlikelyRounds(const PileState& state, std::vector<ItemSearch*> unlikely,
                                      std::vector<Candidate>& candidates, PlanStats& stats) {
  // Random rounds over the unlikely list while too few candidates: one untried grasp of each.
  std::mt19937_64 rng(stateSeed(state, config_.seed_salt));
  auto enough = [&] { return candidates.size() >= static_cast<std::size_t>(config_.min_candidates); };
  for (int round = 0; round < config_.unlikely_rounds && !enough() && !unlikely.empty(); ++round) {
    ++stats.unlikely_rounds_run;
    std::vector<ItemSearch*> still_unlikely;
    for (std::size_t u = 0; u < unlikely.size(); ++u) {
      ItemSearch* item = unlikely[u];
      if (enough()) {  // stop searching; nothing more is needed
        still_unlikely.insert(still_unlikely.end(), unlikely.begin() + static_cast<std::ptrdiff_t>(u), unlikely.end());
        break;
      }
      std::vector<std::size_t> untried;
      for (std::size_t k = 0; k < item->grasps(); ++k) {
        if (!item->tried[k]) untried.push_back(k);
      }
      if (untried.empty()) continue;  // nothing left to draw: the item leaves the list
      std::uniform_int_distribution<std::size_t> pick(0, untried.size() - 1);
      if (!tryGrasp(state, *item, untried[pick(rng)], 2, candidates)) still_unlikely.push_back(item);
    }
    unlikely.swap(still_unlikely);
  }
}

std::vector<Candidate> CandidatePlanner::plan(const PileState& state, SearchMode mode, PlanStats* stats) {
  checker_.setState(state);
  if (seed_checker_) seed_checker_->setState(state);
  auto grasp_checks = [&] { return checker_.graspChecks() + (seed_checker_ ? seed_checker_->graspChecks() : 0); };
  auto narrowphase_queries = [&] {
    return checker_.narrowphaseQueries() + (seed_checker_ ? seed_checker_->narrowphaseQueries() : 0);
  };
  const std::uint64_t checks_before = grasp_checks();
  const std::uint64_t queries_before = narrowphase_queries();
  PlanStats local;

  std::vector<Candidate> candidates;
  std::vector<ItemSearch> items = itemSearches(state);
  if (mode == SearchMode::Exhaustive) {
    for (ItemSearch& item : items) {
      for (std::size_t k = 0; k < item.grasps(); ++k) {
        if (tryGrasp(state, item, k, 0, candidates)) break;
      }
    }
  } else {
    std::vector<ItemSearch*> unlikely = firstPass(state, items, candidates);
    local.unlikely_after_first_pass = static_cast<int>(unlikely.size());
    unlikelyRounds(state, std::move(unlikely), candidates, local);
  }
  if (config_.pushes) {
    std::vector<Candidate> pushes = planPushes(state, local);
    candidates.insert(candidates.end(), pushes.begin(), pushes.end());
  }
  local.grasps_checked = grasp_checks() - checks_before - local.pushes_checked;
  local.narrowphase_queries = narrowphase_queries() - queries_before;
  if (stats) *stats = local;
  return candidates;
}

std::vector<PushPose> CandidatePlanner::proposedPushes(const PileState& state, std::size_t slot) const {
  const ItemPose& pose = state.items.at(slot);
  const std::vector<Eigen::Vector3d>& local_points = item_points_.at(static_cast<std::size_t>(pose.item_id));
  const Eigen::Quaterniond q = pose.orientation.normalized();
  std::vector<Eigen::Vector3d> points;
  points.reserve(local_points.size());
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : local_points) {
    points.push_back(pose.position_m + q * v);
    box.extend(points.back());
  }
  if (points.empty()) return {};
  const Eigen::Vector2d centre = pose.position_m.head<2>();
  std::vector<Eigen::Vector3d> directions;
  if (centre.norm() > 0.01) directions.push_back(Eigen::Vector3d(-centre.x(), -centre.y(), 0.0).normalized());
  // The nearest neighbour (by centre distance) whose bounds touch the item's, 5 mm apart at most.
  double nearest = std::numeric_limits<double>::infinity();
  Eigen::Vector2d away = Eigen::Vector2d::Zero();
  const Eigen::AlignedBox3d reach(box.min() - Eigen::Vector3d::Constant(0.005), box.max() + Eigen::Vector3d::Constant(0.005));
  for (std::size_t other = 0; other < state.items.size(); ++other) {
    if (other == slot) continue;
    const Eigen::AlignedBox3d other_box = itemBounds(state.items[other]);
    if (!reach.intersects(other_box)) continue;
    const Eigen::Vector2d d = centre - state.items[other].position_m.head<2>();
    if (d.norm() > 1e-6 && d.norm() < nearest) {
      nearest = d.norm();
      away = d / d.norm();
    }
  }
  auto add_direction = [&](const Eigen::Vector3d& dir) {
    for (const Eigen::Vector3d& d : directions) {
      if (d.dot(dir) > std::cos(M_PI / 8)) return;  // within 22.5 deg of one already there
    }
    directions.push_back(dir);
  };
  if (std::isfinite(nearest)) add_direction(Eigen::Vector3d(away.x(), away.y(), 0.0));
  // Then every 45 deg, those closest to the crate centre's direction first: what the two
  // above cannot reach (an item flush against a wall) may still be pushed along it.
  std::vector<Eigen::Vector3d> compass;
  for (int k = 0; k < config_.push_compass_directions; ++k) {
    const double a = 2.0 * M_PI * k / config_.push_compass_directions;
    compass.emplace_back(std::cos(a), std::sin(a), 0.0);
  }
  const Eigen::Vector3d inward = centre.norm() > 1e-9 ? Eigen::Vector3d(-centre.x(), -centre.y(), 0.0).normalized()
                                                      : Eigen::Vector3d::UnitX();
  std::stable_sort(compass.begin(), compass.end(),
                   [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return a.dot(inward) > b.dot(inward); });
  for (const Eigen::Vector3d& dir : compass) add_direction(dir);

  const ParallelJawGripper& gripper = checker_.gripper();
  const double tip_z = std::max(0.003, box.min().z() + config_.push_height_fraction * (box.max().z() - box.min().z()));
  // How far ahead of the fingertip centre (towards the item) the gripper reaches at the
  // item's heights, for the jaws across and along the push.
  auto reach_ahead = [&](bool jaws_along) {
    double half = jaws_along ? gripper.finger_thickness_m : 0.5 * gripper.finger_width_m;
    if (box.max().z() > tip_z + gripper.finger_length_m) {
      half = std::max(half, jaws_along ? 0.5 * gripper.palm_width_m : 0.5 * gripper.palm_depth_m);
    }
    if (gripper.hasWrist() && box.max().z() > tip_z + gripper.finger_length_m + gripper.palm_height_m) {
      half = std::max(half, 0.5 * gripper.wrist_diameter_m);
    }
    return half;
  };
  std::vector<PushPose> pushes;
  for (const Eigen::Vector3d& dir : directions) {
    double back = 0.0;  // the item's extent behind its centre, against the push
    for (const Eigen::Vector3d& p : points) back = std::max(back, -(p - pose.position_m).head<2>().dot(dir.head<2>()));
    for (const bool jaws_along : {false, true}) {
      PushPose push;
      push.direction = dir;
      push.length_m = config_.push_length_m;
      push.jaws_along_push = jaws_along;
      const Eigen::Vector2d start = centre - (back + config_.push_gap_m + reach_ahead(jaws_along)) * dir.head<2>();
      push.tip_start_m = Eigen::Vector3d(start.x(), start.y(), tip_z);
      pushes.push_back(push);
    }
  }
  return pushes;
}

bool CandidatePlanner::graspableAlone(const ItemPose& pose) {
  PileState alone;
  alone.items.push_back(pose);
  for (const Candidate& c : plan(alone, SearchMode::Exhaustive)) {
    if (c.action.kind == GraspAction::Kind::Grasp) return true;
  }
  return false;
}

Eigen::AlignedBox3d CandidatePlanner::itemBounds(const ItemPose& pose) const {
  const Eigen::Quaterniond q = pose.orientation.normalized();
  Eigen::AlignedBox3d bounds;
  for (const Eigen::Vector3d& v : item_points_.at(static_cast<std::size_t>(pose.item_id))) bounds.extend(pose.position_m + q * v);
  return bounds;
}

bool CandidatePlanner::checkPushWithDescent(PushPose& push, double highest_tip_z_m, PlanStats& stats) {
  // The vertical sweep down to a higher stop is a part of the sweep down to a lower one (and
  // the path meets fewer walls higher up), so freedom is monotone in the start height: the
  // highest admissible start first, which refuses most proposals with one check.
  PushPose probe = push;
  const bool can_rise = highest_tip_z_m > push.tip_start_m.z();
  if (can_rise) {
    probe.tip_start_m.z() = highest_tip_z_m;
    ++stats.pushes_checked;
    if (checker_.checkPush(probe) != GraspBlock::Free) return false;
  }
  ++stats.pushes_checked;
  const GraspBlock at_height = checker_.checkPush(push);
  if (at_height == GraspBlock::Free) return true;
  // Only a gripper stopped on its way down can start higher; a path into a wall stays one.
  if (!can_rise || at_height == GraspBlock::PushPathHitsWall) return false;
  // Bisect between the blocked and the free height.
  double blocked = push.tip_start_m.z();
  double free = highest_tip_z_m;
  while (free - blocked > config_.push_descent_clearance_m) {
    probe.tip_start_m.z() = 0.5 * (blocked + free);
    ++stats.pushes_checked;
    (checker_.checkPush(probe) == GraspBlock::Free ? free : blocked) = probe.tip_start_m.z();
  }
  push.tip_start_m.z() = free;
  return true;
}

std::vector<Candidate> CandidatePlanner::planPushes(const PileState& state, PlanStats& stats) {
  std::vector<Candidate> out;
  const std::vector<std::size_t> order = slotsByHeight(state);
  const std::size_t count = std::min(order.size(), static_cast<std::size_t>(config_.push_items));
  for (std::size_t r = 0; r < count; ++r) {
    const std::size_t slot = order[r];
    int found = 0;
    const Eigen::AlignedBox3d bounds = itemBounds(state.items[slot]);
    const double highest_tip_z = bounds.min().z() + config_.push_max_height_fraction * (bounds.max().z() - bounds.min().z());
    for (PushPose push : proposedPushes(state, slot)) {
      if (found >= config_.pushes_per_item) break;
      if (!checkPushWithDescent(push, highest_tip_z, stats)) continue;
      ++found;
      Candidate c;
      c.action.kind = GraspAction::Kind::Push;
      c.action.item_id = state.items[slot].item_id;
      c.action.x_m = push.tip_start_m.x();
      c.action.y_m = push.tip_start_m.y();
      c.action.depth_m = push.tip_start_m.z();
      const Eigen::Matrix3d rotation = push.rotation();
      c.action.theta_rad = wrapJawAngle(std::atan2(rotation(1, 0), rotation(0, 0)));
      c.action.gripper_orientation = Eigen::Quaterniond(rotation).normalized();
      c.action.opening_m = 0.0;
      c.action.p_grasp = 0.0;
      c.action.push_direction = push.direction;
      c.action.push_length_m = push.length_m;
      c.grasp_index = -1;
      c.slot = static_cast<int>(slot);
      c.search_pass = 3;
      out.push_back(c);
    }
  }
  return out;
}

}  // namespace deepbin
