// The step-wise episode (see bin_picking_session.hpp).
#include "rollout/bin_picking_session.hpp"

#include "policy/oracle_policies.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace deepbin {

namespace {
const RolloutSetup& checked(const RolloutSetup& setup) {
  if (setup.catalog == nullptr) throw std::invalid_argument("rollout setup: no catalog");
  if (setup.database == nullptr) throw std::invalid_argument("rollout setup: no grasp database");
  return setup;
}
}  // namespace

BinPickingSession::BinPickingSession(const RolloutSetup& setup)
    : sim_(*checked(setup).catalog, setup.sim, setup.gripper),
      planner_(*setup.catalog, *setup.database, setup.gripper, setup.sim.crate, setup.planner),
      time_model_(setup.time_model),
      search_(setup.search) {
  time_model_.validate();
}

const PileState& BinPickingSession::reset(std::uint64_t seed, std::int64_t episode_id, CandidateSource source) {
  started_ = false;  // a reset that throws leaves no episode running
  pile_seed_.reset();
  sim_.reset(seed, episode_id);
  pile_seed_ = seed;
  start(source);
  return sim_.state();
}

const PileState& BinPickingSession::placePile(const std::vector<ItemPose>& items, std::int64_t episode_id,
                                              CandidateSource source) {
  started_ = false;
  pile_seed_.reset();
  sim_.placeItems(items, episode_id);
  start(source);
  return sim_.state();
}

void BinPickingSession::start(CandidateSource source) {
  source_ = source;
  items_at_start_ = static_cast<int>(sim_.state().items.size());
  accumulator_.emplace(sim_.state().episode_id, sim_.config().gamma, items_at_start_, time_model_);
  candidates_per_step_.clear();
  last_step_.reset();
  started_ = true;
  refreshCandidates();
}

void BinPickingSession::refreshCandidates() {
  candidates_.clear();
  if (sim_.done()) return;
  const PileState& state = sim_.state();
  if (source_ == CandidateSource::Oracle) {
    for (std::size_t slot = 0; slot < state.items.size(); ++slot) {
      Candidate c;
      c.action = oracleRemoveAction(state.items[slot]);
      c.slot = static_cast<int>(slot);
      candidates_.push_back(c);
    }
    return;
  }
  candidates_ = planner_.plan(state, search_);
  candidates_per_step_.push_back(static_cast<int>(candidates_.size()));
}

const StepResult& BinPickingSession::step(int index) {
  if (!started_) throw InvalidAction("step: no episode is running (reset first)");
  if (sim_.done()) {
    throw InvalidAction(fmt::format("step: episode {} is over (it ended after step {})", sim_.state().episode_id,
                                    sim_.state().step_index));
  }
  const int count = static_cast<int>(candidates_.size());
  GraspAction action;
  if (index == -1 && count == 0) {
    action.kind = GraspAction::Kind::NoCandidate;
  } else if (index >= 0 && index < count) {
    action = candidates_[static_cast<std::size_t>(index)].action;
  } else {
    throw InvalidAction(fmt::format("step: candidate index {} is not in [0, {}){}", index, count,
                                    count == 0 ? " (no candidates: only -1, the NoCandidate step, is allowed)" : ""));
  }
  last_step_ = sim_.step(action);
  accumulator_->addStep(*last_step_);
  refreshCandidates();
  return *last_step_;
}

EpisodeRecord BinPickingSession::record(double wall_s) const {
  if (!accumulator_) throw std::logic_error("BinPickingSession::record: no episode was started");
  EpisodeRecord record = accumulator_->record(wall_s);
  record.seed = pile_seed_;  // in-process: no simulator worker, the seed is the pile seed
  return record;
}

}  // namespace deepbin
