// Q-function approximators of seed §3.6.2 (linear; MLP 200-10 ReLU -> 1) with all
// parameters in one flat vector, hand-written backpropagation, and SGD/Adam optimizers.
#pragma once

#include "learner/optimizer_config.hpp"
#include "learner/q_features.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace deepbin {

enum class ModelKind { Linear, Mlp };
/// "linear" / "mlp"; throws std::invalid_argument naming the value otherwise.
ModelKind parseModelKind(const std::string& name);
const char* toString(ModelKind kind);

struct ModelShape {
  ModelKind kind = ModelKind::Mlp;
  int state_dim = 0;    // rows of the sparse state block
  int action_dim = 0;   // rows of the dense action block
  int hidden1 = 200;    // MLP only
  int hidden2 = 10;     // MLP only
  int inputDim() const { return state_dim + action_dim; }
  /// Throws std::invalid_argument naming the field when a size is < 1.
  void validate() const;
};

/// q(x) for feature vectors x = [state block | action block].
///
/// Parameter layout of the flat vector (column-major matrices, D = input dim):
///   Linear: w (D), b (1)                                               -> q = w·x + b
///   Mlp:    W1 (hidden1 x D), b1 (hidden1), W2 (hidden2 x hidden1), b2 (hidden2),
///           w3 (hidden2), b3 (1)     -> q = w3·relu(W2 relu(W1 x + b1) + b2) + b3
/// The first layer uses the sparsity of the state block and evaluates it once per distinct
/// state of the batch (candidates of one state share it). Not thread-safe (owns scratch).
class QModel {
 public:
  explicit QModel(const ModelShape& shape);
  const ModelShape& shape() const { return shape_; }
  int parameterCount() const { return static_cast<int>(parameters_.size()); }
  Eigen::VectorXf& parameters() { return parameters_; }
  const Eigen::VectorXf& parameters() const { return parameters_; }
  /// Replaces the parameters; throws std::invalid_argument when the size differs.
  void setParameters(const Eigen::VectorXf& parameters);

  /// He-normal weights (sd sqrt(2 / fan_in)) for the layers followed by ReLU, Xavier-normal
  /// (sd sqrt(2 / (fan_in + fan_out))) for the output layer and the linear model; biases
  /// zero. Draws from `rng` only.
  void initialize(std::mt19937_64& rng);
  /// Gives input columns [begin, end) the first-layer weights of column `begin` (each hidden
  /// unit, or the linear model, then sees them alike). Throws std::out_of_range for a range
  /// outside the input.
  void tieInputColumns(int begin, int end);

  /// q for every sample of `batch` into `q` (samples). Caches what backward() needs.
  /// Throws std::invalid_argument when the batch's dimensions differ from the shape.
  void forward(const FeatureBatch& batch, Eigen::VectorXf& q);
  /// The same q as forward() (up to float rounding order), for inference only: caches nothing,
  /// so a forward()/backward() pair stays valid across it. The MLP path fuses the layers per
  /// sample (no hidden1 x samples matrix); this is what target networks and action choice use.
  void evaluate(const FeatureBatch& batch, Eigen::VectorXf& q);

  /// Gradient of sum_j dq[j] * q_j with respect to the parameters into `gradient`
  /// (resized and overwritten, same layout as parameters()). Must follow forward() on the
  /// same batch with unchanged parameters.
  void backward(const FeatureBatch& batch, const Eigen::VectorXf& dq, Eigen::VectorXf& gradient);

  /// backward() for a `gradient` already of parameterCount() values that is zero in the
  /// first-layer columns of the state block: those are written only where the batch has
  /// non-zeros (no dense clearing), everything else is overwritten. clearStateGradient() on
  /// the same batch restores the zeros afterwards. Throws std::invalid_argument on a wrong size.
  void backwardSparse(const FeatureBatch& batch, const Eigen::VectorXf& dq, Eigen::VectorXf& gradient);
  /// Zeroes the first-layer state columns of `gradient` that `batch` touches.
  void clearStateGradient(const FeatureBatch& batch, Eigen::VectorXf& gradient) const;

  /// parameters -= learning_rate * gradient, as backward() + a plain SGD step would do, but
  /// touching only the first-layer columns the batch's non-zeros select (no dense gradient).
  /// Must follow forward() on the same batch.
  void applySgdStep(const FeatureBatch& batch, const Eigen::VectorXf& dq, double learning_rate);

  /// Views into the flat vector (MLP: W1, b1, W2, b2, w3, b3; Linear: w = W1 as 1 x D, b = b1).
  Eigen::Map<Eigen::MatrixXf> layer1Weights();
  Eigen::Map<Eigen::VectorXf> layer1Bias();

 private:
  static void reserveColumns(Eigen::MatrixXf& m, int rows, int cols);
  /// projection.col(s) = b1 + W1_state x_state for every state s of the batch (columns reserved).
  void projectStates(const FeatureBatch& batch, Eigen::MatrixXf& projection) const;
  /// The first-layer state columns of `w1` (hidden1 x state_dim part) += scale * d1_ x_state^T,
  /// sample by sample in order.
  void scatterStateColumns(const FeatureBatch& batch, float scale, float* w1) const;
  /// d2_, d1_ (first `samples` columns) from dq and the cached activations.
  void computeDeltas(const FeatureBatch& batch, const Eigen::VectorXf& dq);
  /// eval_w2_rows_ <- W2 in row-major order (each output's weights contiguous).
  void buildW2Rows();

  ModelShape shape_;
  Eigen::VectorXf parameters_;
  int cached_samples_ = -1;           // samples of the last forward (MLP)
  int offset_b1_ = 0, offset_W2_ = 0, offset_b2_ = 0, offset_w3_ = 0, offset_b3_ = 0;
  // scratch of the last forward (MLP): columns = samples (capacity may exceed them)
  Eigen::MatrixXf state_projection_;  // (hidden1 x states) W1_state * x_state
  Eigen::MatrixXf h1_;                // (hidden1 x samples) after ReLU
  Eigen::MatrixXf h2_;                // (hidden2 x samples) after ReLU
  Eigen::MatrixXf d1_, d2_;           // backprop deltas
  Eigen::VectorXf linear_state_;      // (states) Linear: w_state · x_state
  // scratch of evaluate()
  Eigen::MatrixXf eval_projection_;   // (hidden1 x states)
  Eigen::VectorXf eval_h1_;           // (2 hidden1) two samples' first layer
  Eigen::VectorXf eval_w2_rows_;      // W2 row-major (hidden2 * hidden1), forward/evaluate/deltas
  std::vector<const float*> action_columns_;
  std::vector<const float*> sample_bases_;  // (samples) the state projection column of each sample
  std::vector<int> hidden2_index_;    // 0 .. hidden2 - 1 (rows of W2 for the gather kernel)
};

/// Gradient-descent step rule with its own state (Adam moments, SGD velocity).
class Optimizer {
 public:
  virtual ~Optimizer() = default;
  virtual OptimizerKind kind() const = 0;
  /// parameters -= update(gradient, learning_rate). Sizes must match the constructor's.
  virtual void step(Eigen::VectorXf& parameters, const Eigen::VectorXf& gradient, double learning_rate) = 0;
  /// Updates taken so far.
  std::int64_t stepCount() const { return steps_; }
  /// Internal state as flat vectors (Adam: m, v; SGD: velocity) for checkpoints.
  virtual std::vector<Eigen::VectorXf*> stateVectors() = 0;
  void setStepCount(std::int64_t steps) { steps_ = steps; }

 protected:
  std::int64_t steps_ = 0;
};

/// Throws std::invalid_argument for a bad config or parameter_count < 1.
std::unique_ptr<Optimizer> makeOptimizer(const OptimizerConfig& config, int parameter_count);

}  // namespace deepbin
