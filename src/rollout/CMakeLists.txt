# deepbin_rollout: whole episodes in one process (sim + planner + a policy), no LCM; for fast
# experiments, benchmarks and users who want the environment as a library.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_rollout STATIC ${sources})
target_link_libraries(deepbin_rollout PUBLIC deepbin_sim deepbin_planner deepbin_policy deepbin_evaluation deepbin_learner)
