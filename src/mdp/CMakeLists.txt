# deepbin_mdp: the pile MDP's plain state/action/step-result structs (Eigen only, no physics).
add_library(deepbin_mdp STATIC pile_types.cpp)
target_link_libraries(deepbin_mdp PUBLIC deepbin_common)
