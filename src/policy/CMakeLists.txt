# deepbin_policy: the one Policy interface (a choice among a state's candidates, batched for
# several workers), the baseline rules (random, greedy, greedy_highest) and the oracles (lowest,
# highest). The learner's DqnPolicy implements it; the agent, the rollouts and Python choose through it.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_policy STATIC ${sources})
target_link_libraries(deepbin_policy PUBLIC deepbin_mdp deepbin_common PRIVATE fmt::fmt)
