// Linear and MLP Q models on a flat parameter vector, sparse first layer, hand-written backprop;
// SGD (with optional momentum) and Adam.
#include "learner/q_model.hpp"

#include "learner/dense_kernels.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace deepbin {

ModelKind parseModelKind(const std::string& name) {
  if (name == "linear") return ModelKind::Linear;
  if (name == "mlp") return ModelKind::Mlp;
  throw std::invalid_argument(fmt::format("model kind '{}': expected 'linear' or 'mlp'", name));
}

const char* toString(ModelKind kind) { return kind == ModelKind::Linear ? "linear" : "mlp"; }

void ModelShape::validate() const {
  if (state_dim < 0) throw std::invalid_argument(fmt::format("ModelShape.state_dim = {} must be >= 0", state_dim));
  if (action_dim < 1) throw std::invalid_argument(fmt::format("ModelShape.action_dim = {} must be >= 1", action_dim));
  if (kind == ModelKind::Mlp && (hidden1 < 1 || hidden2 < 1)) {
    throw std::invalid_argument(fmt::format("ModelShape hidden sizes {}, {} must be >= 1", hidden1, hidden2));
  }
}

QModel::QModel(const ModelShape& shape) : shape_(shape) {
  shape_.validate();
  const int d = shape_.inputDim();
  if (shape_.kind == ModelKind::Linear) {
    offset_b1_ = d;
    parameters_ = Eigen::VectorXf::Zero(d + 1);
  } else {
    const int h1 = shape_.hidden1, h2 = shape_.hidden2;
    offset_b1_ = h1 * d;
    offset_W2_ = offset_b1_ + h1;
    offset_b2_ = offset_W2_ + h2 * h1;
    offset_w3_ = offset_b2_ + h2;
    offset_b3_ = offset_w3_ + h2;
    parameters_ = Eigen::VectorXf::Zero(offset_b3_ + 1);
    hidden2_index_.resize(h2);
    for (int r = 0; r < h2; ++r) hidden2_index_[r] = r;
  }
}

void QModel::setParameters(const Eigen::VectorXf& parameters) {
  if (parameters.size() != parameters_.size()) {
    throw std::invalid_argument(fmt::format("QModel::setParameters: {} values, the model has {}", parameters.size(),
                                            parameters_.size()));
  }
  parameters_ = parameters;
}

Eigen::Map<Eigen::MatrixXf> QModel::layer1Weights() {
  const int rows = shape_.kind == ModelKind::Linear ? 1 : shape_.hidden1;
  return Eigen::Map<Eigen::MatrixXf>(parameters_.data(), rows, shape_.inputDim());
}

Eigen::Map<Eigen::VectorXf> QModel::layer1Bias() {
  const int rows = shape_.kind == ModelKind::Linear ? 1 : shape_.hidden1;
  return Eigen::Map<Eigen::VectorXf>(parameters_.data() + offset_b1_, rows);
}

void QModel::initialize(std::mt19937_64& rng) {
  std::normal_distribution<float> normal(0.0f, 1.0f);
  auto fill = [&](int offset, int count, double sd) {
    for (int i = 0; i < count; ++i) parameters_[offset + i] = static_cast<float>(sd) * normal(rng);
  };
  parameters_.setZero();
  const int d = shape_.inputDim();
  if (shape_.kind == ModelKind::Linear) {
    fill(0, d, std::sqrt(2.0 / (d + 1)));  // Xavier (fan_in d, fan_out 1)
    return;
  }
  const int h1 = shape_.hidden1, h2 = shape_.hidden2;
  // He for the ReLU layers. The first layer's fan-in counts the non-zeros a sample actually
  // has rather than all d rows would make the pre-activations larger; d keeps the standard rule.
  fill(0, h1 * d, std::sqrt(2.0 / d));
  fill(offset_W2_, h2 * h1, std::sqrt(2.0 / h1));
  fill(offset_w3_, h2, std::sqrt(2.0 / (h2 + 1)));  // Xavier for the linear output
}

void QModel::tieInputColumns(int begin, int end) {
  const int d = shape_.inputDim();
  if (begin < 0 || end > d || begin >= end) {
    throw std::out_of_range(fmt::format("QModel::tieInputColumns: columns [{}, {}) not a range of [0, {})", begin, end, d));
  }
  // Column c of the first layer: w[c] (linear) or W1's column c, hidden1 values from c * hidden1.
  const int rows = shape_.kind == ModelKind::Linear ? 1 : shape_.hidden1;
  for (int c = begin + 1; c < end; ++c) {
    parameters_.segment(static_cast<Eigen::Index>(c) * rows, rows) = parameters_.segment(static_cast<Eigen::Index>(begin) * rows, rows);
  }
}

namespace {
void checkBatch(const ModelShape& shape, const FeatureBatch& batch) {
  if (batch.state_dim != shape.state_dim || batch.action_dim != shape.action_dim) {
    throw std::invalid_argument(fmt::format("QModel: batch dims {}+{} differ from the model's {}+{}", batch.state_dim,
                                            batch.action_dim, shape.state_dim, shape.action_dim));
  }
  if (batch.actions.cols() < batch.samples()) {
    throw std::invalid_argument(fmt::format("QModel: batch has {} action columns for {} samples", batch.actions.cols(),
                                            batch.samples()));
  }
}
}  // namespace

void QModel::forward(const FeatureBatch& batch, Eigen::VectorXf& q) {
  checkBatch(shape_, batch);
  const int n = batch.samples();
  const int states = batch.states();
  const int d = shape_.inputDim();
  const auto actions = batch.actions.leftCols(n);
  q.resize(n);
  if (shape_.kind == ModelKind::Linear) {
    const float* w = parameters_.data();
    linear_state_.resize(states);
    for (int s = 0; s < states; ++s) {
      float sum = 0.0f;
      for (int k = batch.state_start[s]; k < batch.state_start[s + 1]; ++k) sum += w[batch.state_index[k]] * batch.state_value[k];
      linear_state_[s] = sum;
    }
    const Eigen::Map<const Eigen::RowVectorXf> w_action(w + shape_.state_dim, shape_.action_dim);
    q.noalias() = (w_action * actions).transpose();
    const float b = parameters_[offset_b1_];
    for (int j = 0; j < n; ++j) q[j] += linear_state_[batch.sample_state[j]] + b;
    return;
  }
  const int h1 = shape_.hidden1, h2 = shape_.hidden2;
  const Eigen::Map<const Eigen::MatrixXf> W1(parameters_.data(), h1, d);
  const Eigen::Map<const Eigen::VectorXf> b1(parameters_.data() + offset_b1_, h1);
  const Eigen::Map<const Eigen::MatrixXf> W2(parameters_.data() + offset_W2_, h2, h1);
  const Eigen::Map<const Eigen::VectorXf> b2(parameters_.data() + offset_b2_, h2);
  const Eigen::Map<const Eigen::VectorXf> w3(parameters_.data() + offset_w3_, h2);
  const float b3 = parameters_[offset_b3_];

  // Scratch keeps its capacity across calls (no reallocation when batch sizes vary).
  reserveColumns(state_projection_, h1, states);
  reserveColumns(h1_, h1, n);
  reserveColumns(h2_, h2, n);
  cached_samples_ = n;
  projectStates(batch, state_projection_);
  auto H1 = h1_.leftCols(n);
  auto H2 = h2_.leftCols(n);
  // One fused pass per sample: shared state projection + the few action columns, ReLU.
  const int a_dim = shape_.action_dim;
  const int a_offset = shape_.state_dim;
  action_columns_.resize(a_dim);
  for (int c = 0; c < a_dim; ++c) action_columns_[c] = W1.col(a_offset + c).data();
  const float* action_values = batch.actions.data();  // column-major, action_dim rows
  sample_bases_.resize(n);
  for (int j = 0; j < n; ++j) sample_bases_[j] = state_projection_.col(batch.sample_state[j]).data();
  kernels::projectReluBatch(sample_bases_.data(), action_columns_.data(), action_values, a_dim, n, H1.data(), h1, h1);
  // Second layer with W2's rows contiguous, two samples at a time (2 x 5 accumulators for h2 = 10).
  buildW2Rows();
  kernels::denseReluBatch(eval_w2_rows_.data(), b2.data(), H1.data(), h1, h1, h2, n, H2.data(), h2);
  q.noalias() = H2.transpose() * w3;
  q.array() += b3;
}

void QModel::buildW2Rows() {
  const int h1 = shape_.hidden1, h2 = shape_.hidden2;
  eval_w2_rows_.resize(static_cast<Eigen::Index>(h2) * h1);
  Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(eval_w2_rows_.data(), h2, h1) =
      Eigen::Map<const Eigen::MatrixXf>(parameters_.data() + offset_W2_, h2, h1);
}

void QModel::evaluate(const FeatureBatch& batch, Eigen::VectorXf& q) {
  if (shape_.kind == ModelKind::Linear) {
    // No activations to cache beyond linear_state_, which backward() does not use.
    forward(batch, q);
    return;
  }
  checkBatch(shape_, batch);
  const int n = batch.samples();
  const int states = batch.states();
  const int h1 = shape_.hidden1, h2 = shape_.hidden2;
  const float* p = parameters_.data();
  const Eigen::Map<const Eigen::VectorXf> b1(p + offset_b1_, h1);
  q.resize(n);
  reserveColumns(eval_projection_, h1, states);
  eval_h1_.resize(2 * h1);  // two samples at a time
  buildW2Rows();  // W2 is column-major (h2 x h1); the fused kernel wants each output's weights contiguous
  projectStates(batch, eval_projection_);
  const int a_dim = shape_.action_dim;
  action_columns_.resize(a_dim);
  for (int c = 0; c < a_dim; ++c) action_columns_[c] = p + static_cast<std::size_t>(shape_.state_dim + c) * h1;
  const float* action_values = batch.actions.data();
  const float* b2 = p + offset_b2_;
  const float* w3 = p + offset_w3_;
  const float b3 = p[offset_b3_];
  sample_bases_.resize(n);
  for (int j = 0; j < n; ++j) sample_bases_[j] = eval_projection_.col(batch.sample_state[j]).data();
  kernels::mlpQBatch(sample_bases_.data(), action_columns_.data(), action_values, a_dim, n, h1, eval_w2_rows_.data(), b2,
                     w3, b3, h2, eval_h1_.data(), q.data());
}

void QModel::projectStates(const FeatureBatch& batch, Eigen::MatrixXf& projection) const {
  const int h1 = shape_.hidden1;
  const float* w1 = parameters_.data();
  const Eigen::Map<const Eigen::VectorXf> b1(w1 + offset_b1_, h1);
  const int states = batch.states();
  // The first-layer columns a state selects are scattered over W1 (MBs for 10 slots x 96 items,
  // more than L2): fetch those of the state kAhead further on while this one is summed.
  constexpr int kAhead = 2;
  auto prefetch = [&](int s) {
    const int first = batch.state_start[s];
    kernels::prefetchColumns(w1, batch.state_index.data() + first, batch.state_start[s + 1] - first, h1);
  };
  for (int s = 0; s < std::min(kAhead, states); ++s) prefetch(s);
  for (int s = 0; s < states; ++s) {
    if (s + kAhead < states) prefetch(s + kAhead);
    float* column = projection.col(s).data();
    Eigen::Map<Eigen::VectorXf>(column, h1) = b1;
    const int first = batch.state_start[s];
    kernels::gatherAxpy(w1, batch.state_index.data() + first, batch.state_value.data() + first,
                        batch.state_start[s + 1] - first, column, h1);
  }
}

void QModel::scatterStateColumns(const FeatureBatch& batch, float scale, float* w1) const {
  const int h1 = shape_.hidden1;
  const int n = batch.samples();
  const auto D1 = d1_.leftCols(n);
  for (int j = 0; j < n; ++j) {
    const int s = batch.sample_state[j];
    const int first = batch.state_start[s];
    kernels::scatterAxpy(scale, D1.col(j).data(), batch.state_index.data() + first, batch.state_value.data() + first,
                         batch.state_start[s + 1] - first, w1, h1);
  }
}

void QModel::reserveColumns(Eigen::MatrixXf& m, int rows, int cols) {
  if (m.rows() != rows || m.cols() < cols) m.resize(rows, std::max<Eigen::Index>(cols, 2 * m.cols()));
}

void QModel::computeDeltas(const FeatureBatch& batch, const Eigen::VectorXf& dq) {
  const int n = batch.samples();
  if (cached_samples_ != n) throw std::logic_error("QModel: call forward() on this batch before backward()");
  const int h1 = shape_.hidden1, h2 = shape_.hidden2;
  const Eigen::Map<const Eigen::MatrixXf> W2(parameters_.data() + offset_W2_, h2, h1);
  const Eigen::Map<const Eigen::VectorXf> w3(parameters_.data() + offset_w3_, h2);
  reserveColumns(d1_, h1, n);
  reserveColumns(d2_, h2, n);
  auto D1 = d1_.leftCols(n);
  auto D2 = d2_.leftCols(n);
  D2.noalias() = w3 * dq.transpose();
  D2.array() *= (h2_.leftCols(n).array() > 0.0f).cast<float>();
  // D1 = W2^T D2 per sample as a sum of W2's rows, masked by the ReLU. (eval_w2_rows_ holds
  // W2's rows already: forward() built them, from the same parameters.)
  const auto H1 = h1_.leftCols(n);
  for (int j = 0; j < n; ++j) {
    float* d1 = D1.col(j).data();
    std::fill_n(d1, h1, 0.0f);
    kernels::gatherAxpy(eval_w2_rows_.data(), hidden2_index_.data(), D2.col(j).data(), h2, d1, h1);
    const float* a = H1.col(j).data();
    for (int i = 0; i < h1; ++i) d1[i] = a[i] > 0.0f ? d1[i] : 0.0f;
  }
}

void QModel::backward(const FeatureBatch& batch, const Eigen::VectorXf& dq, Eigen::VectorXf& gradient) {
  gradient.setZero(parameters_.size());
  backwardSparse(batch, dq, gradient);
}

void QModel::clearStateGradient(const FeatureBatch& batch, Eigen::VectorXf& gradient) const {
  if (gradient.size() != parameters_.size()) {
    throw std::invalid_argument(fmt::format("QModel::clearStateGradient: gradient has {} values, the model has {}",
                                            gradient.size(), parameters_.size()));
  }
  const int rows = shape_.kind == ModelKind::Linear ? 1 : shape_.hidden1;
  for (int k = 0; k < batch.state_start[batch.states()]; ++k) {
    std::fill_n(gradient.data() + static_cast<std::size_t>(batch.state_index[k]) * rows, rows, 0.0f);
  }
}

void QModel::backwardSparse(const FeatureBatch& batch, const Eigen::VectorXf& dq, Eigen::VectorXf& gradient) {
  checkBatch(shape_, batch);
  const int n = batch.samples();
  if (dq.size() != n) throw std::invalid_argument(fmt::format("QModel::backward: dq has {} values for {} samples", dq.size(), n));
  if (gradient.size() != parameters_.size()) {
    throw std::invalid_argument(fmt::format("QModel::backwardSparse: gradient has {} values, the model has {}",
                                            gradient.size(), parameters_.size()));
  }
  const int d = shape_.inputDim();
  const auto actions = batch.actions.leftCols(n);
  if (shape_.kind == ModelKind::Linear) {
    float* g = gradient.data();
    // The state entries accumulate; the action entries and the bias are overwritten below.
    for (int j = 0; j < n; ++j) {
      const int s = batch.sample_state[j];
      for (int k = batch.state_start[s]; k < batch.state_start[s + 1]; ++k) g[batch.state_index[k]] += dq[j] * batch.state_value[k];
    }
    Eigen::Map<Eigen::VectorXf>(g + shape_.state_dim, shape_.action_dim).noalias() = actions * dq;
    gradient[offset_b1_] = dq.sum();
    return;
  }
  const int h1 = shape_.hidden1, h2 = shape_.hidden2;
  computeDeltas(batch, dq);
  const auto H1 = h1_.leftCols(n);
  const auto H2 = h2_.leftCols(n);
  const auto D1 = d1_.leftCols(n);
  const auto D2 = d2_.leftCols(n);
  Eigen::Map<Eigen::MatrixXf> gW1(gradient.data(), h1, d);
  Eigen::Map<Eigen::VectorXf>(gradient.data() + offset_w3_, h2).noalias() = H2 * dq;
  gradient[offset_b3_] = dq.sum();
  Eigen::Map<Eigen::MatrixXf>(gradient.data() + offset_W2_, h2, h1).noalias() = D2 * H1.transpose();
  Eigen::Map<Eigen::VectorXf>(gradient.data() + offset_b2_, h2) = D2.rowwise().sum();
  gW1.rightCols(shape_.action_dim).noalias() = D1 * actions.transpose();
  Eigen::Map<Eigen::VectorXf>(gradient.data() + offset_b1_, h1) = D1.rowwise().sum();
  scatterStateColumns(batch, 1.0f, gW1.data());
}

void QModel::applySgdStep(const FeatureBatch& batch, const Eigen::VectorXf& dq, double learning_rate) {
  checkBatch(shape_, batch);
  const int n = batch.samples();
  if (dq.size() != n) throw std::invalid_argument(fmt::format("QModel::applySgdStep: dq has {} values for {} samples", dq.size(), n));
  const float lr = static_cast<float>(learning_rate);
  const int d = shape_.inputDim();
  const auto actions = batch.actions.leftCols(n);
  float* p = parameters_.data();
  if (shape_.kind == ModelKind::Linear) {
    for (int j = 0; j < n; ++j) {
      const int s = batch.sample_state[j];
      const float scale = lr * dq[j];
      for (int k = batch.state_start[s]; k < batch.state_start[s + 1]; ++k) p[batch.state_index[k]] -= scale * batch.state_value[k];
    }
    Eigen::Map<Eigen::VectorXf>(p + shape_.state_dim, shape_.action_dim).noalias() -= lr * (actions * dq);
    p[offset_b1_] -= lr * dq.sum();
    return;
  }
  const int h1 = shape_.hidden1, h2 = shape_.hidden2;
  computeDeltas(batch, dq);  // with the parameters before the step
  const auto H1 = h1_.leftCols(n);
  const auto H2 = h2_.leftCols(n);
  const auto D1 = d1_.leftCols(n);
  const auto D2 = d2_.leftCols(n);
  Eigen::Map<Eigen::MatrixXf> W1(p, h1, d);
  Eigen::Map<Eigen::VectorXf>(p + offset_w3_, h2).noalias() -= lr * (H2 * dq);
  p[offset_b3_] -= lr * dq.sum();
  Eigen::Map<Eigen::MatrixXf>(p + offset_W2_, h2, h1).noalias() -= lr * (D2 * H1.transpose());
  Eigen::Map<Eigen::VectorXf>(p + offset_b2_, h2) -= lr * D2.rowwise().sum();
  W1.rightCols(shape_.action_dim).noalias() -= lr * (D1 * actions.transpose());
  Eigen::Map<Eigen::VectorXf>(p + offset_b1_, h1) -= lr * D1.rowwise().sum();
  scatterStateColumns(batch, -lr, W1.data());
}

namespace {

void checkSizes(const Eigen::VectorXf& parameters, const Eigen::VectorXf& gradient, Eigen::Index expected) {
  if (parameters.size() != expected || gradient.size() != expected) {
    throw std::invalid_argument(fmt::format("optimizer step: {} parameters and {} gradient values, expected {}",
                                            parameters.size(), gradient.size(), expected));
  }
}

class SgdOptimizer final : public Optimizer {
 public:
  SgdOptimizer(const OptimizerConfig& config, int count) : momentum_(static_cast<float>(config.momentum)) {
    velocity_ = Eigen::VectorXf::Zero(momentum_ > 0.0f ? count : 0);
    count_ = count;
  }
  OptimizerKind kind() const override { return OptimizerKind::Sgd; }
  void step(Eigen::VectorXf& parameters, const Eigen::VectorXf& gradient, double learning_rate) override {
    checkSizes(parameters, gradient, count_);
    const float lr = static_cast<float>(learning_rate);
    if (momentum_ > 0.0f) {
      velocity_ = momentum_ * velocity_ + gradient;
      parameters.noalias() -= lr * velocity_;
    } else {
      parameters.noalias() -= lr * gradient;
    }
    ++steps_;
  }
  std::vector<Eigen::VectorXf*> stateVectors() override { return {&velocity_}; }

 private:
  float momentum_;
  int count_;
  Eigen::VectorXf velocity_;
};

class AdamOptimizer final : public Optimizer {
 public:
  AdamOptimizer(const OptimizerConfig& config, int count)
      : beta1_(config.beta1), beta2_(config.beta2), epsilon_(static_cast<float>(config.epsilon)) {
    m_ = Eigen::VectorXf::Zero(count);
    v_ = Eigen::VectorXf::Zero(count);
  }
  OptimizerKind kind() const override { return OptimizerKind::Adam; }
  void step(Eigen::VectorXf& parameters, const Eigen::VectorXf& gradient, double learning_rate) override {
    checkSizes(parameters, gradient, m_.size());
    ++steps_;
    const double t = static_cast<double>(steps_);
    // Bias corrections folded into the step size and epsilon (Kingma & Ba, end of §2).
    const double c1 = 1.0 - std::pow(beta1_, t), c2 = 1.0 - std::pow(beta2_, t);
    const float step_size = static_cast<float>(learning_rate * std::sqrt(c2) / c1);
    const float eps_hat = static_cast<float>(epsilon_ * std::sqrt(c2));
    // One fused pass over parameters, m, v and gradient. Every parameter moves each step while
    // its m != 0, so the step is dense; its cost is one sqrt and one division per parameter.
    kernels::adamStep(parameters.data(), m_.data(), v_.data(), gradient.data(), static_cast<int>(parameters.size()),
                      static_cast<float>(beta1_), static_cast<float>(beta2_), step_size, eps_hat);
  }
  std::vector<Eigen::VectorXf*> stateVectors() override { return {&m_, &v_}; }

 private:
  double beta1_, beta2_;
  float epsilon_;
  Eigen::VectorXf m_, v_;
};

}  // namespace

std::unique_ptr<Optimizer> makeOptimizer(const OptimizerConfig& config, int parameter_count) {
  config.validate();
  if (parameter_count < 1) throw std::invalid_argument(fmt::format("makeOptimizer: parameter_count = {} must be >= 1", parameter_count));
  if (config.kind == OptimizerKind::Sgd) return std::make_unique<SgdOptimizer>(config, parameter_count);
  return std::make_unique<AdamOptimizer>(config, parameter_count);
}

}  // namespace deepbin
