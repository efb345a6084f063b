// phi_simple and phi_complete (seed §3.6.1), phi_stack and phi_pile built as a sparse state
// block + dense action block.
#include "learner/q_features.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

namespace deepbin {

ActionFeatures toActionFeatures(const GraspAction& a) {
  ActionFeatures f;
  f.item_id = a.item_id;
  f.x_m = a.x_m;
  f.y_m = a.y_m;
  f.theta_rad = a.theta_rad;
  f.depth_m = a.depth_m;
  f.p_grasp = a.p_grasp;
  f.push = a.kind == GraspAction::Kind::Push;
  if (f.push) {
    f.push_dx = a.push_direction.x();
    f.push_dy = a.push_direction.y();
    f.push_length_m = a.push_length_m;
  } else {
    f.tilt_rad = approachTiltRad(a);
    f.opening_m = a.opening_m;
  }
  return f;
}

std::vector<ActionFeatures> toActionFeatures(const std::vector<GraspAction>& actions) {
  std::vector<ActionFeatures> out;
  out.reserve(actions.size());
  for (const GraspAction& a : actions) out.push_back(toActionFeatures(a));
  return out;
}

FeatureKind parseFeatureKind(const std::string& name) {
  if (name == "simple") return FeatureKind::Simple;
  if (name == "complete") return FeatureKind::Complete;
  if (name == "stack") return FeatureKind::Stack;
  if (name == "pile") return FeatureKind::Pile;
  if (name == "local") return FeatureKind::Local;
  throw std::invalid_argument(
      fmt::format("feature kind '{}': expected 'simple', 'complete', 'stack', 'pile' or 'local'", name));
}

const char* toString(FeatureKind kind) {
  switch (kind) {
    case FeatureKind::Simple: return "simple";
    case FeatureKind::Complete: return "complete";
    case FeatureKind::Stack: return "stack";
    case FeatureKind::Pile: return "pile";
    case FeatureKind::Local: return "local";
  }
  return "?";
}

int FeatureSpec::slotDim() const {
  if (kind == FeatureKind::Local) return 0;  // no item slots
  return kind == FeatureKind::Complete ? catalog_size + 7 : catalog_size;
}
int FeatureSpec::stateDim() const { return max_items * slotDim(); }
int FeatureSpec::actionDim() const {
  switch (kind) {
    case FeatureKind::Simple: return 3;
    case FeatureKind::Complete:
    case FeatureKind::Stack: return 6;
    case FeatureKind::Pile:
    case FeatureKind::Local: return 15;
  }
  return 0;
}
int FeatureSpec::nonZerosPerItem() const {
  if (kind == FeatureKind::Local) return 0;
  return kind == FeatureKind::Complete ? 8 : 1;
}
bool FeatureSpec::hasPileActionBlock() const { return kind == FeatureKind::Pile || kind == FeatureKind::Local; }

void FeatureSpec::validate() const {
  if (catalog_size < 1) throw std::invalid_argument(fmt::format("FeatureSpec.catalog_size = {} must be >= 1", catalog_size));
  if (max_items < 1) throw std::invalid_argument(fmt::format("FeatureSpec.max_items = {} must be >= 1", max_items));
  if (!(length_unit_m > 0.0) || !std::isfinite(length_unit_m)) {
    throw std::invalid_argument(fmt::format("FeatureSpec.length_unit_m = {} must be a positive length", length_unit_m));
  }
}

void FeatureBatch::clear(int new_state_dim, int new_action_dim) {
  state_dim = new_state_dim;
  action_dim = new_action_dim;
  state_start.assign(1, 0);
  state_index.clear();
  state_value.clear();
  sample_state.clear();
  if (actions.rows() != action_dim) actions.resize(action_dim, 0);  // else keep the columns as capacity
}

Eigen::MatrixXf FeatureBatch::dense() const {
  Eigen::MatrixXf x = Eigen::MatrixXf::Zero(state_dim + action_dim, samples());
  for (int j = 0; j < samples(); ++j) {
    const int s = sample_state[j];
    for (int k = state_start[s]; k < state_start[s + 1]; ++k) x(state_index[k], j) += state_value[k];
    x.col(j).tail(action_dim) = actions.col(j);
  }
  return x;
}

FeatureBuilder::FeatureBuilder(const FeatureSpec& spec) : spec_(spec) { spec_.validate(); }

void FeatureBuilder::checkState(const FeatureBatch& batch, const ItemPose* items, int item_count) const {
  if (batch.state_dim != spec_.stateDim() || batch.action_dim != spec_.actionDim()) {
    throw std::invalid_argument(fmt::format("FeatureBuilder::addState: batch dims {}+{} differ from the spec's {}+{}",
                                            batch.state_dim, batch.action_dim, spec_.stateDim(), spec_.actionDim()));
  }
  if (item_count > spec_.max_items) {
    throw std::invalid_argument(
        fmt::format("features: state has {} items, more than max_items = {}", item_count, spec_.max_items));
  }
  for (int i = 0; i < item_count; ++i) {
    const ItemPose& p = items[i];
    if (p.item_id < 0 || p.item_id >= spec_.catalog_size) {
      throw std::invalid_argument(fmt::format("features: items[{}].item_id = {} outside the catalog [0, {})", i,
                                              p.item_id, spec_.catalog_size));
    }
    if (!p.position_m.allFinite() || !p.orientation.coeffs().allFinite()) {
      throw std::invalid_argument(fmt::format("features: items[{}] (item {}) has a non-finite pose", i, p.item_id));
    }
  }
}

void FeatureBuilder::orderByHeight(const ItemPose* items, int item_count) {
  // The same order as std::stable_sort by this comparison (which would allocate a buffer on
  // every call) for the few items of a state.
  auto before = [&](int a, int b) {
    const double za = items[a].position_m.z(), zb = items[b].position_m.z();
    if (za != zb) return za > zb;
    return items[a].item_id < items[b].item_id;
  };
  order_.resize(item_count);
  constexpr int kRankedMax = 32;
  if (item_count <= kRankedMax) {
    // Rank by counting (branch-free, faster than a data-dependent sort for a few items):
    // rank(i) = #{j : j sorts before i}, with the original index as the last tie-break.
    double z[kRankedMax];
    int id[kRankedMax];
    for (int i = 0; i < item_count; ++i) {
      z[i] = items[i].position_m.z();
      id[i] = items[i].item_id;
    }
    // Heights alone first, rounded to float (the count vectorises): float(z_j) > float(z_i)
    // implies z_j > z_i, so without equal rounded heights these ranks are distinct and are
    // the full ones. Equal ones give equal ranks, which is detected, and the full formula decides.
    float zf[kRankedMax + 4];
    const int padded = (item_count + 3) / 4 * 4;
    for (int i = 0; i < item_count; ++i) zf[i] = static_cast<float>(z[i]);
    for (int i = item_count; i < padded; ++i) zf[i] = -std::numeric_limits<float>::infinity();  // below every height
    std::uint32_t taken = 0;
    bool ties = false;
    for (int i = 0; i < item_count; ++i) {
      int rank = 0;
      for (int j = 0; j < padded; ++j) rank += zf[j] > zf[i];
      ties |= (taken >> rank) & 1u;
      taken |= 1u << rank;
      order_[rank] = i;
    }
    for (int i = 0; ties && i < item_count; ++i) {
      int rank = 0;
      for (int j = 0; j < item_count; ++j) {
        rank += (z[j] > z[i]) | ((z[j] == z[i]) & ((id[j] < id[i]) | ((id[j] == id[i]) & (j < i))));
      }
      order_[rank] = i;
    }
  } else {
    for (int i = 0; i < item_count; ++i) {
      int k = i;
      for (; k > 0 && before(i, order_[k - 1]); --k) order_[k] = order_[k - 1];
      order_[k] = i;
    }
  }
}

void FeatureBuilder::writeSlots(FeatureBatch& batch, const ItemPose* items, int item_count) const {
  const int slot_dim = spec_.slotDim();
  const double per_unit = 1.0 / spec_.length_unit_m;
  // Sized once, then written in place (no capacity check per non-zero).
  const std::size_t first = batch.state_index.size();
  const int per_item = spec_.nonZerosPerItem();
  batch.state_index.resize(first + static_cast<std::size_t>(per_item) * item_count);
  batch.state_value.resize(batch.state_index.size());
  int* index = batch.state_index.data() + first;
  float* value = batch.state_value.data() + first;
  for (int k = 0; k < item_count; ++k) {
    const ItemPose& p = items[order_[k]];
    const int base = k * slot_dim;
    if (spec_.kind != FeatureKind::Complete) {
      index[k] = base + p.item_id;
      value[k] = static_cast<float>(p.position_m.z() * per_unit);
    } else {
      index[8 * k] = base + p.item_id;
      value[8 * k] = 1.0f;
      const double sign = p.orientation.w() < 0.0 ? -1.0 : 1.0;
      const double values[7] = {p.position_m.x() * per_unit, p.position_m.y() * per_unit, p.position_m.z() * per_unit,
                                sign * p.orientation.w(),
                                sign * p.orientation.x(), sign * p.orientation.y(), sign * p.orientation.z()};
      for (int c = 0; c < 7; ++c) {
        index[8 * k + 1 + c] = base + spec_.catalog_size + c;
        value[8 * k + 1 + c] = static_cast<float>(values[c]);
      }
    }
  }
}

int FeatureBuilder::addState(FeatureBatch& batch, const ItemPose* items, int item_count) {
  checkState(batch, items, item_count);
  if (spec_.stateDim() > 0) {  // (phi_local: the items enter through each action block only)
    orderByHeight(items, item_count);
    writeSlots(batch, items, item_count);
  }
  batch.state_start.push_back(static_cast<int>(batch.state_index.size()));
  return batch.states() - 1;
}

void FeatureBuilder::addSample(FeatureBatch& batch, int state, const ActionFeatures& a, const TargetInfo& target) {
  const double target_z_m = target.z_m;
  if (state < 0 || state >= batch.states()) {
    throw std::invalid_argument(fmt::format("FeatureBuilder::addSample: state {} not in the batch ({} states)", state,
                                            batch.states()));
  }
  if (!std::isfinite(a.x_m) || !std::isfinite(a.y_m) || !std::isfinite(a.theta_rad) || !std::isfinite(a.depth_m) ||
      !std::isfinite(a.p_grasp) || !std::isfinite(target_z_m) || !std::isfinite(a.tilt_rad) ||
      !std::isfinite(a.opening_m) || !std::isfinite(a.push_dx) || !std::isfinite(a.push_dy) ||
      !std::isfinite(a.push_length_m)) {
    throw std::invalid_argument(fmt::format("features: action on item {} has a non-finite field", a.item_id));
  }
  const int j = batch.samples();
  batch.sample_state.push_back(state);
  if (batch.actions.cols() <= j) {
    batch.actions.conservativeResize(batch.action_dim, std::max<Eigen::Index>(8, 2 * batch.actions.cols()));
  }
  const double per_unit = 1.0 / spec_.length_unit_m;
  if (spec_.hasPileActionBlock()) {
    float* col = batch.actions.col(j).data();
    col[0] = a.push ? 1.0f : 0.0f;
    col[1] = static_cast<float>(a.depth_m * per_unit);
    col[2] = static_cast<float>(a.p_grasp);
    col[3] = static_cast<float>(target_z_m * per_unit);
    col[4] = static_cast<float>(target.below_top_m * per_unit);
    col[5] = static_cast<float>(0.1 * target.above_near);
    col[6] = static_cast<float>(0.1 * target.above);
    col[7] = static_cast<float>(0.1 * target.below_near);
    col[8] = a.push ? 0.0f : static_cast<float>(std::sin(a.tilt_rad));
    col[9] = a.push ? 0.0f : static_cast<float>(a.opening_m * per_unit);
    col[10] = static_cast<float>(std::abs(target.x_m) * per_unit);
    col[11] = static_cast<float>(std::abs(target.y_m) * per_unit);
    double inward = 0.0;
    const double r = std::hypot(target.x_m, target.y_m);
    if (a.push && r > 1e-9) inward = -(a.push_dx * target.x_m + a.push_dy * target.y_m) / r;
    col[12] = static_cast<float>(inward);
    col[13] = a.push ? static_cast<float>(0.1 * target.ahead) : 0.0f;
    col[14] = a.push ? static_cast<float>(a.push_length_m * per_unit) : 0.0f;
  } else if (spec_.kind != FeatureKind::Complete) {
    batch.actions(0, j) = static_cast<float>(a.depth_m * per_unit);
    batch.actions(1, j) = static_cast<float>(a.p_grasp);
    batch.actions(2, j) = static_cast<float>(target_z_m * per_unit);
    if (spec_.kind == FeatureKind::Stack) {
      batch.actions(3, j) = static_cast<float>(target.below_top_m * per_unit);
      batch.actions(4, j) = static_cast<float>(0.1 * target.above_near);
      batch.actions(5, j) = static_cast<float>(0.1 * target.above);
    }
  } else {
    batch.actions(0, j) = static_cast<float>(a.x_m * per_unit);
    batch.actions(1, j) = static_cast<float>(a.y_m * per_unit);
    batch.actions(2, j) = static_cast<float>(std::cos(2.0 * a.theta_rad));
    batch.actions(3, j) = static_cast<float>(std::sin(2.0 * a.theta_rad));
    batch.actions(4, j) = static_cast<float>(a.depth_m * per_unit);
    batch.actions(5, j) = static_cast<float>(a.p_grasp);
  }
}

const ItemPose& FeatureBuilder::findItem(const ItemPose* items, int item_count, int item_id) {
  for (int i = 0; i < item_count; ++i) {
    if (items[i].item_id == item_id) return items[i];
  }
  throw std::invalid_argument(fmt::format("features: action targets item {}, which is not in the state", item_id));
}

double FeatureBuilder::targetZ(const ItemPose* items, int item_count, int item_id) {
  return findItem(items, item_count, item_id).position_m.z();
}

TargetInfo FeatureBuilder::target(const ItemPose* items, int item_count, int item_id) {
  const ItemPose& self = findItem(items, item_count, item_id);
  TargetInfo info;
  info.z_m = self.position_m.z();
  double top = info.z_m;
  // Squared distances decide all but a band of relative width 1e-9 around the radius, where
  // the norm itself decides (so the counts are those of norm() <= kStackRadiusM, bit for bit).
  constexpr double kRadius2 = kStackRadiusM * kStackRadiusM;
  for (int i = 0; i < item_count; ++i) {
    const ItemPose& p = items[i];
    if (&p == &self) continue;
    top = std::max(top, p.position_m.z());
    const Eigen::Vector2d d = p.position_m.head<2>() - self.position_m.head<2>();
    const double d2 = d.squaredNorm();
    const bool near =
        d2 < kRadius2 * (1.0 - 1e-9) || (d2 <= kRadius2 * (1.0 + 1e-9) && d.norm() <= kStackRadiusM);
    if (p.position_m.z() < info.z_m) {
      info.below_near += near;
      continue;
    }
    if (p.position_m.z() == info.z_m) continue;
    ++info.above;
    info.above_near += near;
  }
  info.x_m = self.position_m.x();
  info.y_m = self.position_m.y();
  info.below_top_m = top - info.z_m;
  return info;
}

TargetInfo FeatureBuilder::targetFor(const ItemPose* items, int item_count, int item_id) const {
  switch (spec_.kind) {
    case FeatureKind::Stack:
    case FeatureKind::Pile:
    case FeatureKind::Local: return target(items, item_count, item_id);
    case FeatureKind::Simple: {
      TargetInfo info;
      info.z_m = findItem(items, item_count, item_id).position_m.z();
      return info;
    }
    case FeatureKind::Complete: break;
  }
  findItem(items, item_count, item_id);  // the same check (phi_complete's action block has no target field)
  return TargetInfo{};
}

TargetInfo FeatureBuilder::targetFor(const ItemPose* items, int item_count, const ActionFeatures& action) const {
  TargetInfo info = targetFor(items, item_count, action.item_id);
  if (spec_.hasPileActionBlock() && action.push) info.ahead = pushAhead(items, item_count, action);
  return info;
}

int FeatureBuilder::pushAhead(const ItemPose* items, int item_count, const ActionFeatures& action) {
  const ItemPose& self = findItem(items, item_count, action.item_id);
  if (!action.push) return 0;
  const Eigen::Vector2d direction(action.push_dx, action.push_dy);
  const double reach = action.push_length_m + kPushReachM;
  int ahead = 0;
  for (int i = 0; i < item_count; ++i) {
    const ItemPose& p = items[i];
    if (&p == &self) continue;
    const Eigen::Vector2d d = p.position_m.head<2>() - self.position_m.head<2>();
    // What rests on the target (phi_stack's near-above) travels with it, not in its way.
    if (p.position_m.z() > self.position_m.z() && d.norm() <= kStackRadiusM) continue;
    const double along = d.dot(direction);
    const double across = std::abs(d.x() * direction.y() - d.y() * direction.x());
    ahead += along > 0.0 && along <= reach && across <= kPushHalfWidthM;
  }
  return ahead;
}

FeatureBatch FeatureBuilder::build(const PileState& state, const std::vector<ActionFeatures>& candidates) {
  FeatureBatch batch;
  batch.clear(spec_.stateDim(), spec_.actionDim());
  const int s = addState(batch, state);
  for (const ActionFeatures& a : candidates) {
    addSample(batch, s, a, targetFor(state.items.data(), static_cast<int>(state.items.size()), a));
  }
  batch.actions.conservativeResize(batch.action_dim, batch.samples());
  return batch;
}

Eigen::VectorXf FeatureBuilder::dense(const PileState& state, const ActionFeatures& action) {
  return build(state, {action}).dense().col(0);
}

}  // namespace deepbin
