# deepbin_planner: collision-free top-down grasp candidates per pile state (FCL).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  add_library(deepbin_planner STATIC ${sources})
  target_link_libraries(deepbin_planner PUBLIC deepbin_graspdb deepbin_gripper deepbin_mdp PRIVATE fcl fmt::fmt)
else()
  add_library(deepbin_planner INTERFACE)
  target_link_libraries(deepbin_planner INTERFACE deepbin_graspdb deepbin_gripper)
endif()
