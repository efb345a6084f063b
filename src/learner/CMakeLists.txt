# deepbin_learner: policies, episode statistics and evaluation summaries.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(deepbin_learner STATIC ${sources})
target_link_libraries(deepbin_learner PUBLIC deepbin_mdp deepbin_files PRIVATE nlohmann_json::nlohmann_json fmt::fmt Boost::headers)
