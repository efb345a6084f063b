// DQN agent: ε-greedy selection, replay, batched TD targets with a masked max over the next
// candidates, Huber/MSE gradient steps, target sync, checkpoints; learning-curve helper.
#include "learner/dqn_agent.hpp"

#include "evaluation/episode_stats.hpp"
#include "learner/binary_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

namespace deepbin {

namespace {
constexpr char kCheckpointMagic[8] = {'D', 'B', 'D', 'Q', 'N', 'C', 'K', '\0'};
// Version 2 added the features' length unit (the config's last field); version 1 had metres.
constexpr std::uint32_t kCheckpointVersion = 4;  // 2: feature length unit, 3: prioritized replay, tied slot init, ensemble, 4: behaviour, bootstrap, uncertainty penalty
constexpr std::uint32_t kOldestCheckpointVersion = 1;

ModelShape shapeFor(const DqnConfig& config, const FeatureSpec& spec, ModelKind model) {
  ModelShape shape;
  shape.kind = model;
  shape.state_dim = spec.stateDim();
  shape.action_dim = spec.actionDim();
  shape.hidden1 = config.hidden1;
  shape.hidden2 = config.hidden2;
  return shape;
}

FeatureSpec specFor(const DqnConfig& config, FeatureKind features, int catalog_size) {
  FeatureSpec spec;
  spec.kind = features;
  spec.catalog_size = catalog_size;
  spec.max_items = config.max_items;
  spec.length_unit_m = config.feature_length_unit_m;
  spec.validate();
  return spec;
}

std::uint64_t mixSeed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::string rngState(const std::mt19937_64& rng) {
  std::ostringstream s;
  s << rng;
  return s.str();
}

void setRngState(std::mt19937_64& rng, const std::string& state, const std::string& file) {
  std::istringstream s(state);
  s >> rng;
  if (!s) throw CheckpointError(fmt::format("{}: bad generator state", file));
}

void putConfig(BlobWriter& w, const DqnConfig& c) {
  w.put<std::int32_t>(c.batch_size);
  w.put<std::int32_t>(c.replay_capacity);
  w.put<std::int32_t>(c.target_update_every);
  w.put<std::int32_t>(c.learn_every);
  w.put<std::int32_t>(c.learning_starts);
  w.put<double>(c.gamma);
  w.put<double>(c.learning_rate_start);
  w.put<double>(c.learning_rate_end);
  w.put<std::int64_t>(c.lr_decay_steps);
  w.put<double>(c.epsilon_start);
  w.put<double>(c.epsilon_end);
  w.put<std::int64_t>(c.epsilon_decay_steps);
  w.put<std::int32_t>(static_cast<std::int32_t>(c.loss));
  w.put<double>(c.huber_delta);
  w.put<std::uint8_t>(c.double_dqn ? 1 : 0);
  w.put<std::int32_t>(static_cast<std::int32_t>(c.optimizer.kind));
  w.put<double>(c.optimizer.beta1);
  w.put<double>(c.optimizer.beta2);
  w.put<double>(c.optimizer.epsilon);
  w.put<double>(c.optimizer.momentum);
  w.put<std::int32_t>(c.hidden1);
  w.put<std::int32_t>(c.hidden2);
  w.put<std::int32_t>(c.max_items);
  w.put<std::int32_t>(c.max_candidates);
  w.put<double>(c.feature_length_unit_m);  // since version 2
  w.put<std::uint8_t>(c.prioritized_replay ? 1 : 0);  // since version 3
  w.put<double>(c.priority_alpha);
  w.put<double>(c.priority_beta_start);
  w.put<double>(c.priority_beta_end);
  w.put<std::int64_t>(c.priority_beta_steps);
  w.put<double>(c.priority_epsilon);
  w.put<std::uint8_t>(c.tied_slot_init ? 1 : 0);
  w.put<std::int32_t>(c.ensemble_size);
  w.put<std::int32_t>(static_cast<std::int32_t>(c.behaviour));  // since version 4
  w.put<std::int32_t>(static_cast<std::int32_t>(c.bootstrap));
  w.put<double>(c.uncertainty_penalty);
}

DqnConfig getConfig(BlobReader& r, std::uint32_t version) {
  DqnConfig c;
  c.batch_size = r.get<std::int32_t>("batch_size");
  c.replay_capacity = r.get<std::int32_t>("replay_capacity");
  c.target_update_every = r.get<std::int32_t>("target_update_every");
  c.learn_every = r.get<std::int32_t>("learn_every");
  c.learning_starts = r.get<std::int32_t>("learning_starts");
  c.gamma = r.get<double>("gamma");
  c.learning_rate_start = r.get<double>("learning_rate_start");
  c.learning_rate_end = r.get<double>("learning_rate_end");
  c.lr_decay_steps = r.get<std::int64_t>("lr_decay_steps");
  c.epsilon_start = r.get<double>("epsilon_start");
  c.epsilon_end = r.get<double>("epsilon_end");
  c.epsilon_decay_steps = r.get<std::int64_t>("epsilon_decay_steps");
  const auto loss = r.get<std::int32_t>("loss");
  if (loss != 0 && loss != 1) throw std::runtime_error(fmt::format("{}: loss kind {} unknown", r.what(), loss));
  c.loss = static_cast<LossKind>(loss);
  c.huber_delta = r.get<double>("huber_delta");
  c.double_dqn = r.get<std::uint8_t>("double_dqn") != 0;
  const auto opt = r.get<std::int32_t>("optimizer.kind");
  if (opt != 0 && opt != 1) throw std::runtime_error(fmt::format("{}: optimizer kind {} unknown", r.what(), opt));
  c.optimizer.kind = static_cast<OptimizerKind>(opt);
  c.optimizer.beta1 = r.get<double>("optimizer.beta1");
  c.optimizer.beta2 = r.get<double>("optimizer.beta2");
  c.optimizer.epsilon = r.get<double>("optimizer.epsilon");
  c.optimizer.momentum = r.get<double>("optimizer.momentum");
  c.hidden1 = r.get<std::int32_t>("hidden1");
  c.hidden2 = r.get<std::int32_t>("hidden2");
  c.max_items = r.get<std::int32_t>("max_items");
  c.max_candidates = r.get<std::int32_t>("max_candidates");
  c.feature_length_unit_m = version >= 2 ? r.get<double>("feature_length_unit_m") : 1.0;  // version 1: metres
  if (version >= 3) {  // before: uniform replay (the defaults of the other fields)
    c.prioritized_replay = r.get<std::uint8_t>("prioritized_replay") != 0;
    c.priority_alpha = r.get<double>("priority_alpha");
    c.priority_beta_start = r.get<double>("priority_beta_start");
    c.priority_beta_end = r.get<double>("priority_beta_end");
    c.priority_beta_steps = r.get<std::int64_t>("priority_beta_steps");
    c.priority_epsilon = r.get<double>("priority_epsilon");
    c.tied_slot_init = r.get<std::uint8_t>("tied_slot_init") != 0;
    c.ensemble_size = r.get<std::int32_t>("ensemble_size");
  }
  if (version >= 4) {  // before: the networks' own epsilon-greedy behaviour, Q-learning's max
    const auto behaviour = r.get<std::int32_t>("behaviour");
    if (behaviour < 0 || behaviour > static_cast<int>(BehaviourKind::GreedyHighest)) {
      throw std::runtime_error(fmt::format("{}: behaviour kind {} unknown", r.what(), behaviour));
    }
    c.behaviour = static_cast<BehaviourKind>(behaviour);
    const auto bootstrap = r.get<std::int32_t>("bootstrap");
    if (bootstrap != 0 && bootstrap != 1) throw std::runtime_error(fmt::format("{}: bootstrap kind {} unknown", r.what(), bootstrap));
    c.bootstrap = static_cast<BootstrapKind>(bootstrap);
    c.uncertainty_penalty = r.get<double>("uncertainty_penalty");
  }
  return c;
}

}  // namespace

void toImportanceWeights(std::vector<double>& probabilities, int held, double beta) {
  double largest = 0.0;
  for (double& p : probabilities) {
    if (!(p > 0.0 && p <= 1.0)) throw std::invalid_argument(fmt::format("toImportanceWeights: probability {} outside (0, 1]", p));
    p = std::pow(static_cast<double>(held) * p, -beta);
    largest = std::max(largest, p);
  }
  for (double& p : probabilities) p /= largest;
}

DqnAgent::DqnAgent(const DqnConfig& config, FeatureKind features, ModelKind model, int catalog_size, std::uint64_t seed)
    : config_((config.validate(), config)),
      spec_(specFor(config, features, catalog_size)),
      features_(spec_),
      replay_(replayConfigFor(config)),
      replay_features_(spec_, replay_.config()),
      seed_(seed),
      init_rng_(mixSeed(seed, 0)),
      explore_rng_(mixSeed(seed, 1)),
      replay_rng_(mixSeed(seed, 2)),
      last_loss_(std::numeric_limits<double>::quiet_NaN()) {
  // Members are initialised one after the other from init_rng_, so member 0 is the network a
  // single-network agent of the same seed has.
  members_.reserve(config_.ensemble_size);
  for (int k = 0; k < config_.ensemble_size; ++k) {
    const ModelShape shape = shapeFor(config_, spec_, model);
    Member m{QModel(shape), QModel(shape), nullptr, {}};
    m.optimizer = makeOptimizer(config_.optimizer, m.online.parameterCount());
    m.online.initialize(init_rng_);
    if (config_.tied_slot_init && spec_.stateDim() > 0) {  // (no item slots to tie in phi_local)
      for (int slot = 0; slot < spec_.max_items; ++slot) {
        const int begin = slot * spec_.slotDim();
        m.online.tieInputColumns(begin, begin + spec_.catalog_size);
      }
    }
    members_.push_back(std::move(m));
  }
  syncTarget();
}

double DqnAgent::epsilon() const { return config_.epsilonSchedule().value(steps_); }
double DqnAgent::learningRate() const { return config_.learningRateSchedule().value(steps_); }

DqnAgent::Member& DqnAgent::memberAt(int member) {
  if (member < 0 || member >= ensembleSize()) {
    throw std::out_of_range(fmt::format("DqnAgent: ensemble member {} outside [0, {})", member, ensembleSize()));
  }
  return members_[static_cast<std::size_t>(member)];
}

void DqnAgent::syncTarget() {
  for (Member& m : members_) m.target.parameters() = m.online.parameters();
}

void DqnAgent::meanQ(bool target, const FeatureBatch& batch, Eigen::VectorXf& q) {
  auto network = [&](Member& m) -> QModel& { return target ? m.target : m.online; };
  network(members_.front()).evaluate(batch, q);
  if (members_.size() == 1) return;  // one network: its q exactly
  for (std::size_t k = 1; k < members_.size(); ++k) {
    network(members_[k]).evaluate(batch, member_q_);
    q += member_q_;
  }
  q /= static_cast<float>(members_.size());
}

void DqnAgent::onlineQ(const FeatureBatch& batch, Eigen::VectorXf& q) { meanQ(false, batch, q); }

void DqnAgent::actionScores(const FeatureBatch& batch, Eigen::VectorXf& score) {
  const double penalty = config_.uncertainty_penalty;
  if (penalty == 0.0 || members_.size() == 1) {
    meanQ(false, batch, score);  // the mean exactly
    return;
  }
  const int n = batch.samples();
  member_qs_.resize(n, static_cast<Eigen::Index>(members_.size()));
  for (std::size_t k = 0; k < members_.size(); ++k) {
    members_[k].online.evaluate(batch, member_q_);
    member_qs_.col(static_cast<Eigen::Index>(k)) = member_q_;
  }
  // Per candidate (row): the members' mean and population sd, in double.
  const Eigen::MatrixXd qs = member_qs_.cast<double>();
  const Eigen::VectorXd mean = qs.rowwise().mean();
  const Eigen::VectorXd sd = (qs.colwise() - mean).array().square().rowwise().mean().sqrt().matrix();
  score = (mean - penalty * sd).cast<float>();
}

std::vector<double> DqnAgent::actionScores(const PileState& state, const std::vector<ActionFeatures>& candidates) {
  if (candidates.empty()) return {};
  const FeatureBatch batch = features_.build(state, candidates);
  actionScores(batch, q_);
  return std::vector<double>(q_.data(), q_.data() + q_.size());
}

std::vector<double> DqnAgent::qValues(const PileState& state, const std::vector<ActionFeatures>& candidates) {
  if (candidates.empty()) return {};
  const FeatureBatch batch = features_.build(state, candidates);
  onlineQ(batch, q_);
  return std::vector<double>(q_.data(), q_.data() + q_.size());
}

double DqnAgent::targetMaxQ(const PileState& state, const std::vector<ActionFeatures>& candidates) {
  if (candidates.empty()) return 0.0;
  const FeatureBatch batch = features_.build(state, candidates);
  meanQ(true, batch, next_q_);
  return next_q_.maxCoeff();
}

int DqnAgent::selectAction(const PileState& state, const std::vector<ActionFeatures>& candidates, bool explore) {
  if (candidates.empty()) throw std::invalid_argument("DqnAgent::selectAction: no candidates");
  if (explore) {
    const int random = drawExploration(static_cast<int>(candidates.size()));
    if (random >= 0) return random;
  }
  const std::vector<double> score = actionScores(state, candidates);
  return static_cast<int>(std::max_element(score.begin(), score.end()) - score.begin());
}

void DqnAgent::setUncertaintyPenalty(double penalty) {
  DqnConfig changed = config_;
  changed.uncertainty_penalty = penalty;
  changed.validate();
  config_ = changed;
}

int DqnAgent::drawExploration(int candidates) {
  if (candidates < 1) throw std::invalid_argument("DqnAgent::drawExploration: no candidates");
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  if (!(unit(explore_rng_) < epsilon())) return -1;
  std::uniform_int_distribution<int> pick(0, candidates - 1);
  return pick(explore_rng_);
}

void DqnAgent::observe(const Transition& t) {
  // Fail here, naming the field, rather than at sampling time.
  FeatureBuilder::targetZ(t.state.items.data(), static_cast<int>(t.state.items.size()), t.action.item_id);
  for (const ActionFeatures& c : t.next_candidates) {
    try {
      FeatureBuilder::targetZ(t.next_state.items.data(), static_cast<int>(t.next_state.items.size()), c.item_id);
    } catch (const std::invalid_argument&) {
      throw std::invalid_argument(fmt::format("DqnAgent::observe: next candidate on item {} not in next_state", c.item_id));
    }
  }
  replay_.add(t);
  ++steps_;
  if (steps_ % config_.learn_every == 0 && replay_.size() >= std::max(config_.learning_starts, 1)) learnOnce();
  if (steps_ % config_.target_update_every == 0) syncTarget();
}

void DqnAgent::computeTargets(const std::vector<int>& slots, Member& member) {
  const int n = static_cast<int>(slots.size());
  next_batch_.clear(spec_.stateDim(), spec_.actionDim());
  next_sample_owner_.clear();
  // The records of the slots (a few ahead fetched meanwhile: random slots come from memory).
  constexpr int kAhead = 4;
  for (int i = 0; i < std::min(kAhead, n); ++i) replay_features_.prefetch(slots[i]);
  for (int i = 0; i < n; ++i) {
    if (i + kAhead < n) replay_features_.prefetch(slots[i + kAhead]);
    const int samples = replay_features_.addNext(slots[i], next_batch_);  // none when done
    next_sample_owner_.insert(next_sample_owner_.end(), samples, i);
  }
  td_target_.resize(n);
  for (int i = 0; i < n; ++i) td_target_[i] = replay_features_.reward(slots[i]);
  if (next_batch_.samples() == 0) return;
  member.target.evaluate(next_batch_, next_q_);
  const float gamma = static_cast<float>(config_.gamma);
  const int m = next_batch_.samples();
  if (!config_.double_dqn) {
    // Masked max: only the stored candidates of each next state (count = mask) enter.
    for (int j = 0; j < m;) {
      const int owner = next_sample_owner_[j];
      float best = next_q_[j];
      for (++j; j < m && next_sample_owner_[j] == owner; ++j) best = std::max(best, next_q_[j]);
      td_target_[owner] += gamma * best;
    }
    return;
  }
  Eigen::VectorXf& online_q = next_online_q_;
  member.online.evaluate(next_batch_, online_q);
  for (int j = 0; j < m;) {
    const int owner = next_sample_owner_[j];
    int best = j;
    for (++j; j < m && next_sample_owner_[j] == owner; ++j) {
      if (online_q[j] > online_q[best]) best = j;
    }
    td_target_[owner] += gamma * next_q_[best];
  }
}

std::vector<double> DqnAgent::tdTargets(const std::vector<int>& slots, int member) {
  Member& m = memberAt(member);
  for (int slot : slots) {
    if (slot < 0 || slot >= replay_.size()) {
      throw std::out_of_range(fmt::format("DqnAgent::tdTargets: slot {} outside [0, {})", slot, replay_.size()));
    }
  }
  replay_features_.sync(replay_);
  computeTargets(slots, m);
  return std::vector<double>(td_target_.data(), td_target_.data() + td_target_.size());
}

double DqnAgent::learnOnce() {
  if (replay_.size() == 0) throw std::logic_error("DqnAgent::learnOnce: the replay buffer is empty");
  replay_features_.sync(replay_);  // the transitions added since the last update
  double loss = 0.0;
  for (Member& m : members_) loss += learnMember(m);
  ++updates_;
  last_loss_ = loss / static_cast<double>(members_.size());
  return last_loss_;
}

double DqnAgent::learnMember(Member& member) {
  const bool prioritized = config_.prioritized_replay;
  if (prioritized) {
    replay_.samplePrioritized(replay_rng_, config_.batch_size, slots_, probabilities_);
  } else {
    slots_ = replay_.sampleIndices(replay_rng_, config_.batch_size);
  }
  const std::vector<int>& slots = slots_;
  computeTargets(slots, member);
  const int n = static_cast<int>(slots.size());
  batch_.clear(spec_.stateDim(), spec_.actionDim());
  for (int i = 0; i < n; ++i) replay_features_.addCurrent(slots[i], batch_);
  QModel& online = member.online;
  online.forward(batch_, q_);
  // Importance weights of prioritized draws; 1 else.
  std::vector<double>& weight = probabilities_;
  if (prioritized) toImportanceWeights(weight, replay_.size(), config_.priorityBetaSchedule().value(steps_));
  dq_.resize(n);
  double loss = 0.0;
  const double delta = config_.huber_delta;
  for (int i = 0; i < n; ++i) {
    const double e = static_cast<double>(q_[i]) - td_target_[i];
    const double w = prioritized ? weight[i] : 1.0;
    if (config_.loss == LossKind::Mse) {
      loss += w * 0.5 * e * e;
      dq_[i] = static_cast<float>(w * e / n);
    } else {
      const double a = std::abs(e);
      loss += w * (a <= delta ? 0.5 * e * e : delta * (a - 0.5 * delta));
      dq_[i] = static_cast<float>(w * std::clamp(e, -delta, delta) / n);
    }
    if (prioritized) {
      // Kept in [1e-6, 1e6] (a NaN error too), so one wild TD error cannot stop the run or
      // take over every draw.
      double priority = std::pow(std::abs(e) + config_.priority_epsilon, config_.priority_alpha);
      if (!(priority > 1e-6)) priority = 1e-6;
      if (!(priority < 1e6)) priority = 1e6;
      replay_.setPriority(slots[i], priority);
    }
  }
  Optimizer& optimizer = *member.optimizer;
  if (optimizer.kind() == OptimizerKind::Sgd && config_.optimizer.momentum == 0.0) {
    // Plain SGD: the same step without a dense gradient (only touched first-layer columns).
    online.applySgdStep(batch_, dq_, learningRate());
    optimizer.setStepCount(optimizer.stepCount() + 1);
  } else {
    // The gradient stays zero in the first-layer state columns between updates, so only the
    // columns this batch touches are written and cleared again (no dense clearing).
    Eigen::VectorXf& gradient = member.gradient;
    if (gradient.size() != online.parameterCount()) gradient.setZero(online.parameterCount());
    online.backwardSparse(batch_, dq_, gradient);
    optimizer.step(online.parameters(), gradient, learningRate());
    online.clearStateGradient(batch_, gradient);
  }
  return loss / n;
}

void DqnAgent::saveCheckpoint(const std::string& path) const {
  BlobWriter w;
  putConfig(w, config_);
  w.put<std::int32_t>(static_cast<std::int32_t>(spec_.kind));
  w.put<std::int32_t>(static_cast<std::int32_t>(modelKind()));
  w.put<std::int32_t>(spec_.catalog_size);
  w.put<std::uint64_t>(seed_);
  w.put<std::int64_t>(steps_);
  w.put<std::int64_t>(updates_);
  w.put<double>(last_loss_);
  w.put<double>(epsilon());        // informational: follows from steps
  w.put<double>(learningRate());   // informational: follows from steps
  w.putString(rngState(init_rng_));
  w.putString(rngState(explore_rng_));
  w.putString(rngState(replay_rng_));
  // One block per ensemble member (config.ensemble_size of them; one before version 3).
  for (const Member& m : members_) {
    w.putVector(m.online.parameters());
    w.putVector(m.target.parameters());
    w.put<std::int32_t>(static_cast<std::int32_t>(m.optimizer->kind()));
    w.put<std::int64_t>(m.optimizer->stepCount());
    const std::vector<Eigen::VectorXf*> state = m.optimizer->stateVectors();
    w.put<std::int32_t>(static_cast<std::int32_t>(state.size()));
    for (const Eigen::VectorXf* v : state) w.putVector(*v);
  }
  writeContainerFile(path, kCheckpointMagic, kCheckpointVersion, w.blob());
}

DqnAgent DqnAgent::loadCheckpoint(const std::string& path, int expected_catalog_size) {
  const std::string file = fmt::format("checkpoint '{}'", path);
  try {
    std::uint32_t version = 0;
    const std::string payload =
        readContainerFile(path, kCheckpointMagic, kOldestCheckpointVersion, kCheckpointVersion, &version);
    BlobReader r(payload, file);
    const DqnConfig config = getConfig(r, version);
    const auto feature_kind = r.get<std::int32_t>("feature_kind");
    const auto model_kind = r.get<std::int32_t>("model_kind");
    if (feature_kind < 0 || feature_kind > static_cast<int>(FeatureKind::Local)) throw CheckpointError(fmt::format("{}: feature kind {} unknown", file, feature_kind));
    if (model_kind != 0 && model_kind != 1) throw CheckpointError(fmt::format("{}: model kind {} unknown", file, model_kind));
    const auto catalog_size = r.get<std::int32_t>("catalog_size");
    if (expected_catalog_size >= 0 && catalog_size != expected_catalog_size) {
      throw CheckpointError(fmt::format("{}: trained for a catalog of {} items, this catalog has {}", file, catalog_size,
                                        expected_catalog_size));
    }
    const auto seed = r.get<std::uint64_t>("seed");
    DqnAgent agent(config, static_cast<FeatureKind>(feature_kind), static_cast<ModelKind>(model_kind), catalog_size, seed);
    agent.steps_ = r.get<std::int64_t>("steps");
    agent.updates_ = r.get<std::int64_t>("updates");
    agent.last_loss_ = r.get<double>("last_loss");
    r.get<double>("epsilon");
    r.get<double>("learning_rate");
    setRngState(agent.init_rng_, r.getString("init_rng"), file);
    setRngState(agent.explore_rng_, r.getString("explore_rng"), file);
    setRngState(agent.replay_rng_, r.getString("replay_rng"), file);
    for (Member& m : agent.members_) {
      m.online.setParameters(r.getVector("online_parameters", m.online.parameterCount()));
      m.target.setParameters(r.getVector("target_parameters", m.target.parameterCount()));
      const auto optimizer_kind = r.get<std::int32_t>("optimizer_kind");
      if (optimizer_kind != static_cast<std::int32_t>(m.optimizer->kind())) {
        throw CheckpointError(fmt::format("{}: optimizer kind {} differs from its config", file, optimizer_kind));
      }
      m.optimizer->setStepCount(r.get<std::int64_t>("optimizer_steps"));
      const std::vector<Eigen::VectorXf*> state = m.optimizer->stateVectors();
      const auto count = r.get<std::int32_t>("optimizer_state_count");
      if (count != static_cast<std::int32_t>(state.size())) {
        throw CheckpointError(fmt::format("{}: {} optimizer state vectors, expected {}", file, count, state.size()));
      }
      for (Eigen::VectorXf* v : state) *v = r.getVector("optimizer_state", v->size());
      if (!m.online.parameters().allFinite() || !m.target.parameters().allFinite()) {
        throw CheckpointError(fmt::format("{}: non-finite network parameters", file));
      }
    }
    if (!r.atEnd()) throw CheckpointError(fmt::format("{}: unexpected bytes after the last field", file));
    return agent;
  } catch (const CheckpointError&) {
    throw;
  } catch (const std::exception& e) {
    const std::string what = e.what();
    // Container errors already name the file; others (config validation) get it here.
    throw CheckpointError(what.find(path) != std::string::npos ? what : fmt::format("{}: {}", file, what));
  }
}

void DqnAgent::loadReplay(const std::string& path) {
  ReplayBuffer loaded = ReplayBuffer::load(path);
  const ReplayConfig& c = loaded.config();
  if (c.capacity != config_.replay_capacity || c.max_items != config_.max_items || c.max_candidates != config_.max_candidates) {
    throw std::runtime_error(fmt::format("replay '{}': capacity/max_items/max_candidates {}/{}/{} differ from the agent's {}/{}/{}",
                                         path, c.capacity, c.max_items, c.max_candidates, config_.replay_capacity,
                                         config_.max_items, config_.max_candidates));
  }
  // A buffer saved without priorities starts them at 1 (and one saved with them drops them)
  // when the run resumes with the other setting.
  loaded.setPrioritized(config_.prioritized_replay);
  replay_ = std::move(loaded);
  replay_features_.invalidate();
}

LearningCurve::LearningCurve(int window, std::size_t kept_written_rows)
    : window_(window), kept_written_rows_(kept_written_rows) {
  if (window < 1) throw std::invalid_argument(fmt::format("LearningCurve: window = {} must be >= 1", window));
}

double LearningCurve::addEpisode(std::int64_t step, double episode_return, double epsilon, double loss) {
  last_.push_back(episode_return);
  sum_ += episode_return;
  if (static_cast<int>(last_.size()) > window_) {
    sum_ -= last_.front();
    last_.pop_front();
  }
  // Recompute occasionally to keep rounding from drifting over long runs.
  if (episodes_ % 1024 == 1023) {
    sum_ = 0.0;
    for (double v : last_) sum_ += v;
  }
  Row row;
  row.episode = episodes_;
  row.step = step;
  row.episode_return = episode_return;
  row.running_average = runningAverage();
  row.epsilon = epsilon;
  row.loss = loss;
  rows_.push_back(row);
  ++episodes_;
  return row.running_average;
}

double LearningCurve::runningAverage() const {
  if (last_.empty()) return std::numeric_limits<double>::quiet_NaN();
  return sum_ / static_cast<double>(last_.size());
}

void LearningCurve::markWritten() {
  written_rows_ = episodes_;
  trimWritten();
}

void LearningCurve::trimWritten() {
  // Drop the oldest rows that are in the file already, beyond the few kept for inspection.
  std::size_t written_held = 0;
  for (const Row& r : rows_) {
    if (r.episode >= written_rows_) break;
    ++written_held;
  }
  while (written_held > kept_written_rows_) {
    rows_.pop_front();
    --written_held;
  }
}

void LearningCurve::writeCsv(const std::filesystem::path& path) {
  std::string tail;
  for (const Row& r : rows_) {
    if (r.episode < written_rows_) continue;
    tail += fmt::format("{},{},{},{},{},{}\n", r.episode, r.step, r.episode_return, r.running_average, r.epsilon, r.loss);
  }
  rewriteCsvKeepingRows(path, "episode,step,return,running_average,epsilon,loss\n",
                        static_cast<std::size_t>(written_rows_), tail);
  markWritten();
}

}  // namespace deepbin
