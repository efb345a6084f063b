// OptimizerConfig: names of the step rules and validation.
#include "learner/optimizer_config.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace deepbin {

OptimizerKind parseOptimizerKind(const std::string& name) {
  if (name == "sgd") return OptimizerKind::Sgd;
  if (name == "adam") return OptimizerKind::Adam;
  throw std::invalid_argument(fmt::format("optimizer '{}': expected 'sgd' or 'adam'", name));
}

const char* toString(OptimizerKind kind) { return kind == OptimizerKind::Sgd ? "sgd" : "adam"; }

void OptimizerConfig::validate() const {
  if (!(beta1 >= 0.0 && beta1 < 1.0)) throw std::invalid_argument(fmt::format("OptimizerConfig.beta1 = {} must be in [0, 1)", beta1));
  if (!(beta2 >= 0.0 && beta2 < 1.0)) throw std::invalid_argument(fmt::format("OptimizerConfig.beta2 = {} must be in [0, 1)", beta2));
  if (!(epsilon > 0.0)) throw std::invalid_argument(fmt::format("OptimizerConfig.epsilon = {} must be > 0", epsilon));
  if (!(momentum >= 0.0 && momentum < 1.0)) {
    throw std::invalid_argument(fmt::format("OptimizerConfig.momentum = {} must be in [0, 1)", momentum));
  }
}

}  // namespace deepbin
