# deepbin_mdp: the pile MDP's plain state/action/step-result structs and the crate's dimensions (Eigen only, no physics).
add_library(deepbin_mdp STATIC pile_types.cpp)  # + crate.hpp (header only)
target_link_libraries(deepbin_mdp PUBLIC deepbin_common)
