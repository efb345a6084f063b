# deepbin_transport: the LCM edge (URL choice, message <-> struct conversion, validation, log replay).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_transport STATIC ${sources})
target_link_libraries(deepbin_transport PUBLIC deepbin_sim deepbin_lcmtypes PRIVATE deepbin_config fmt::fmt spdlog::spdlog)
