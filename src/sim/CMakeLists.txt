# deepbin_sim: the ODE pile simulation (reset, removal, equilibrium, rewards, termination).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_sim STATIC ${sources})
target_compile_definitions(deepbin_sim PRIVATE dDOUBLE)
target_link_libraries(deepbin_sim PUBLIC deepbin_mdp deepbin_catalog deepbin_gripper PRIVATE PkgConfig::ODE fmt::fmt spdlog::spdlog)
