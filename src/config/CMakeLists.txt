# deepbin_config: run configuration files (TOML via toml++, header-only) -> the libraries' config structs.
find_path(TOMLPLUSPLUS_INCLUDE_DIR toml++/toml.h REQUIRED)
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_config STATIC ${sources})
target_include_directories(deepbin_config PUBLIC ${TOMLPLUSPLUS_INCLUDE_DIR})
target_link_libraries(deepbin_config PUBLIC deepbin_learner deepbin_evaluation deepbin_sim deepbin_gripper deepbin_graspdb deepbin_planner deepbin_catalog
                      PRIVATE fmt::fmt)
