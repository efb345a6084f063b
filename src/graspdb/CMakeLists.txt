# deepbin_graspdb: antipodal grasp sampling, Ferrari-Canny quality (qhull), the cached database.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  add_library(deepbin_graspdb STATIC ${sources})
  target_include_directories(deepbin_graspdb PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(deepbin_graspdb PUBLIC deepbin_catalog deepbin_gripper Threads::Threads
                        PRIVATE deepbin_files Qhull::qhullcpp Qhull::qhull_r fmt::fmt spdlog::spdlog)
else()
  add_library(deepbin_graspdb INTERFACE)
  target_include_directories(deepbin_graspdb INTERFACE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(deepbin_graspdb INTERFACE deepbin_catalog deepbin_gripper)
endif()
