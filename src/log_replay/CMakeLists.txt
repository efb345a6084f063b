# deepbin_log_replay: deepbin_sim --replay, re-executes a recorded run.lcmlog (no network) with a
# PileSim built from the run's config and compares it with the log bit for bit.
add_library(deepbin_log_replay STATIC sim_log_replay.cpp)
target_link_libraries(deepbin_log_replay PUBLIC deepbin_transport deepbin_lcmtypes
                      PRIVATE deepbin_sim deepbin_config fmt::fmt spdlog::spdlog)
