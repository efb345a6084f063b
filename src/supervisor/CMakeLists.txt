# deepbin_supervisor: the launcher's child processes (posix_spawn in their own process group,
# readiness and progress pipes, signal forwarding, stop by group) and the child side of the
# handshake (announceReady, reportProgress, writeExitStats). No LCM; of deepbin it uses only
# deepbin_files (the atomic writer of the exit stats).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_supervisor STATIC ${sources})
target_include_directories(deepbin_supervisor PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(deepbin_supervisor PRIVATE deepbin_files fmt::fmt nlohmann_json::nlohmann_json)
