# deepbin_evaluation: what an evaluation reports: per-episode records, their summary (Student-t
# intervals, Welch's and the paired tests), the simulated robot time model (picks per hour), and
# summary.json / episodes.csv written atomically (and an episodes.csv row read back).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_evaluation STATIC ${sources})
target_link_libraries(deepbin_evaluation PUBLIC deepbin_mdp deepbin_files PRIVATE nlohmann_json::nlohmann_json fmt::fmt Boost::headers)
