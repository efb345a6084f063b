# deepbin_render: offscreen snapshots of piles (OSMesa, legacy GL), PNG output (libpng),
# contact sheets, and the snapshot recorder fed by a bounded queue. Knows nothing of LCM.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
find_package(PNG REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
add_library(deepbin_render STATIC ${sources})
# Only OSMesa, never libGL as well (with both, glGetString returns NULL).
target_link_libraries(deepbin_render
  PUBLIC deepbin_mdp deepbin_gripper Threads::Threads
  PRIVATE deepbin_files PkgConfig::OSMESA PNG::PNG fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json)
