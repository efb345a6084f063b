# No process started by the test suite outlives it: every test gets the run marker
# DEEPBIN_TEST_SUITE_RUN=<this build folder> in its environment (inherited by every process it
# starts) and requires the fixture deepbin_test_processes, whose cleanup test
# (suite.NoProcessOutlivesTheSuite, tests/cleanup/leftover_processes.cpp) runs after the last of
# them, also under ctest -j, and fails listing (and stopping) any process still carrying the marker.
# Included by tests/CMakeLists.txt (which defines the cleanup test) and python/CMakeLists.txt.
set(DEEPBIN_TEST_RUN_MARKER "DEEPBIN_TEST_SUITE_RUN=${CMAKE_BINARY_DIR}")
set(DEEPBIN_TEST_PROCESSES_FIXTURE deepbin_test_processes)

# The properties for gtest_discover_tests(... PROPERTIES ...), whose tests exist only at ctest time.
set(DEEPBIN_TEST_PROCESS_PROPERTIES
    ENVIRONMENT "${DEEPBIN_TEST_RUN_MARKER}" FIXTURES_REQUIRED ${DEEPBIN_TEST_PROCESSES_FIXTURE})

# Marks every add_test test of the calling directory (but the cleanup test itself), at the end of
# that directory's CMakeLists.txt (deferred), so tests added after the call are marked too.
function(deepbin_mark_directory_tests)
  get_property(tests DIRECTORY PROPERTY TESTS)
  foreach(test ${tests})
    get_test_property(${test} FIXTURES_CLEANUP cleanup)
    if(cleanup)
      continue()
    endif()
    set_property(TEST ${test} APPEND PROPERTY ENVIRONMENT "${DEEPBIN_TEST_RUN_MARKER}")
    set_property(TEST ${test} APPEND PROPERTY FIXTURES_REQUIRED ${DEEPBIN_TEST_PROCESSES_FIXTURE})
  endforeach()
endfunction()
macro(deepbin_mark_tests_at_end)
  cmake_language(DEFER CALL deepbin_mark_directory_tests)
endmacro()
