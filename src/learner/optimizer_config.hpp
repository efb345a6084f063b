// The gradient-descent step rule's settings (SGD/Adam), apart from the optimizers themselves
// (learner/q_model.hpp) so that configuration code needs no Eigen or network types.
#pragma once

#include <string>

namespace deepbin {

enum class OptimizerKind { Sgd, Adam };
OptimizerKind parseOptimizerKind(const std::string& name);
const char* toString(OptimizerKind kind);

struct OptimizerConfig {
  OptimizerKind kind = OptimizerKind::Adam;
  double beta1 = 0.9;        // Adam
  double beta2 = 0.999;      // Adam
  double epsilon = 1e-8;     // Adam
  double momentum = 0.0;     // SGD (0: plain gradient step)
  void validate() const;
};

}  // namespace deepbin
