# deepbin_learner: learning only: state/candidate features, the Q networks and their optimizers,
# the (prioritized) replay buffer, the DQN agent with its checkpoints, and DqnPolicy (the trained
# network as a deepbin::Policy of deepbin_policy). Episode statistics are deepbin_evaluation's.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_learner STATIC ${sources})
target_link_libraries(deepbin_learner PUBLIC deepbin_policy deepbin_evaluation deepbin_mdp deepbin_files PRIVATE fmt::fmt)
