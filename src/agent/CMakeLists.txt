# deepbin_agent_core: the agent process's logic without LCM: policies over planned candidates,
# per-worker sessions and health, batched decisions, the training schedule and the run's outputs.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_agent_core STATIC ${sources})
target_link_libraries(deepbin_agent_core PUBLIC deepbin_learner deepbin_policy deepbin_evaluation deepbin_mdp deepbin_common
                      PRIVATE nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog)
