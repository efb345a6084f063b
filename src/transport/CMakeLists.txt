# deepbin_transport: the LCM edge (URL choice, message <-> struct conversion, validation, process plumbing).
# Only the plain MDP structs and the message types: no simulator, planner or config.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_transport STATIC ${sources})
target_link_libraries(deepbin_transport PUBLIC deepbin_mdp deepbin_lcmtypes PRIVATE fmt::fmt spdlog::spdlog)
