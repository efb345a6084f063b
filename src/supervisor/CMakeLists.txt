# deepbin_supervisor: the launcher's child processes (posix_spawn in their own process group,
# readiness and progress pipes, signal forwarding, stop by group) and the child side of the
# handshake (announceReady, reportProgress, writeExitStats). No LCM; depends on nothing else
# of deepbin.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_supervisor STATIC ${sources})
target_include_directories(deepbin_supervisor PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(deepbin_supervisor PRIVATE fmt::fmt nlohmann_json::nlohmann_json)
