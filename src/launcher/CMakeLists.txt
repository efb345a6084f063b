# deepbin_launcher_core: what `deepbin eval|train|compare|replay|spy|bench|fuzz` do, on top of the
# supervisor (children, readiness, signals) and the transport's logger probe; apps/deepbin.cpp
# is its command line.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_launcher_core STATIC ${sources})
target_include_directories(deepbin_launcher_core PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(deepbin_launcher_core PUBLIC deepbin_supervisor nlohmann_json::nlohmann_json
                      PRIVATE deepbin_transport deepbin_config deepbin_evaluation deepbin_files fmt::fmt)
list(JOIN DEEPBIN_FUZZ_TARGETS " " fuzz_targets)
target_compile_definitions(deepbin_launcher_core PRIVATE DEEPBIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           DEEPBIN_FUZZ_TARGETS="${fuzz_targets}")
