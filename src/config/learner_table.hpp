// Reader and writer of the run config's [learner] table (learner_table.cpp), for run_config.cpp.
#pragma once

#include "config/run_config.hpp"
#include "config/toml_table.hpp"

namespace deepbin {

void readLearner(config::TableReader& t, LearnerSettings& learner);
void writeLearner(config::TableWriter& t, const LearnerSettings& learner);

}  // namespace deepbin
