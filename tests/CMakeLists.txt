# One GoogleTest executable per library folder, tests/<lib>/*_test.cpp.
include(GoogleTest)
include(${CMAKE_CURRENT_SOURCE_DIR}/test_processes.cmake)
set(DEEPBIN_SHARED_DIR ${PROJECT_SOURCE_DIR}/../shared CACHE PATH "shared/ test data (meshes)")
function(deepbin_test_suite lib)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${lib}/*_test.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(test_${lib} ${sources})
  target_link_libraries(test_${lib} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_include_directories(test_${lib} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(test_${lib} PRIVATE
    DEEPBIN_SHARED_DIR="${DEEPBIN_SHARED_DIR}"
    DEEPBIN_BUILD_DIR="${CMAKE_BINARY_DIR}"
    DEEPBIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(test_${lib} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ${DEEPBIN_TEST_PROCESS_PROPERTIES})
endfunction()
deepbin_test_suite(supervisor deepbin_supervisor)
if(TARGET test_supervisor)
  add_dependencies(test_supervisor deepbin_child_guard)
endif()
deepbin_test_suite(files deepbin_files)
deepbin_test_suite(geometry deepbin_geometry)
deepbin_test_suite(catalog deepbin_catalog)
deepbin_test_suite(sim deepbin_sim)
deepbin_test_suite(gripper deepbin_gripper)
deepbin_test_suite(graspdb deepbin_graspdb)
deepbin_test_suite(planner deepbin_planner)
deepbin_test_suite(policy deepbin_policy)
deepbin_test_suite(evaluation deepbin_evaluation)
deepbin_test_suite(learner deepbin_learner)
deepbin_test_suite(agent deepbin_agent_core deepbin_rollout)
deepbin_test_suite(rollout deepbin_rollout)
deepbin_test_suite(transport deepbin_transport nlohmann_json::nlohmann_json)
deepbin_test_suite(apps deepbin_transport deepbin_config deepbin_files nlohmann_json::nlohmann_json)
deepbin_test_suite(render deepbin_render deepbin_transport deepbin_files)
# The process tests start the real executables.
if(TARGET test_apps)
  add_dependencies(test_apps app_deepbin_sim app_deepbin_agent app_deepbin_planner app_deepbin_compare)
endif()
# The render tests start the renderer, the simulator (live and --replay) and the agent.
if(TARGET test_render)
  add_dependencies(test_render app_deepbin_render app_deepbin_sim app_deepbin_agent)
endif()
deepbin_test_suite(config deepbin_config)
# The launcher: cache paths, bench stats, results, progress, and build/apps/deepbin run as a
# process (eval, fuzz with a fake fuzz build).
deepbin_test_suite(launcher deepbin_launcher_core deepbin_config deepbin_transport nlohmann_json::nlohmann_json)
if(TARGET test_launcher)
  add_dependencies(test_launcher deepbin_launcher)
  list(JOIN DEEPBIN_FUZZ_TARGETS " " fuzz_targets)
  target_compile_definitions(test_launcher PRIVATE DEEPBIN_FUZZ_TARGETS="${fuzz_targets}")
endif()
# Saved fuzz inputs (fuzz/corpus/) through the fuzz targets' checks, and malformed inputs.
deepbin_test_suite(fuzz_regressions ${DEEPBIN_FUZZ_LIBRARIES})
if(TARGET test_fuzz_regressions)
  target_include_directories(test_fuzz_regressions PRIVATE ${PROJECT_SOURCE_DIR})
  list(JOIN DEEPBIN_FUZZ_TARGETS " " fuzz_targets)
  target_compile_definitions(test_fuzz_regressions PRIVATE DEEPBIN_FUZZ_TARGETS="${fuzz_targets}")
endif()
# Grasp database cache names from `deepbin graspdb-path`, and the script's function equal to it.
add_test(NAME script.GraspdbCacheNames
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/graspdb_cache_name_test.sh ${PROJECT_SOURCE_DIR}/deepbin
                 $<TARGET_FILE:deepbin_launcher>)
# Multi-host scale-out test (network namespaces; needs root, else skipped with exit code 77).
if(TARGET test_apps)
  add_test(NAME apps.MultiHost.TrainingAcrossThreeNamespaces
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/multihost_test.sh ${CMAKE_BINARY_DIR}/apps
                   ${CMAKE_BINARY_DIR}/graspdb/builtin.bin)
  set_tests_properties(apps.MultiHost.TrainingAcrossThreeNamespaces PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
# The protocol servers of deepbin_sim and deepbin_planner without processes, and log replay.
deepbin_test_suite(sim_service deepbin_sim_service)
deepbin_test_suite(planner_service deepbin_planner_service)
deepbin_test_suite(log_replay deepbin_log_replay deepbin_sim_service deepbin_config)
# The suite's cleanup fixture (test_processes.cmake): no process started by a test outlives the
# suite; its own check first, on a stray process it starts.
add_executable(deepbin_test_leftovers cleanup/leftover_processes.cpp)
add_test(NAME suite.LeftoverCheckFindsAndStopsAStrayProcess COMMAND deepbin_test_leftovers --self-test)
add_test(NAME suite.NoProcessOutlivesTheSuite COMMAND deepbin_test_leftovers ${CMAKE_BINARY_DIR})
set_tests_properties(suite.NoProcessOutlivesTheSuite PROPERTIES FIXTURES_CLEANUP ${DEEPBIN_TEST_PROCESSES_FIXTURE} TIMEOUT 60)
deepbin_mark_tests_at_end()
