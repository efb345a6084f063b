# libFuzzer targets (clang, -DDEEPBIN_FUZZ=ON): one per message decoder+validator, per mesh
# format of the importer, the URDF reader and the config loader, and one per consumer of the
# messages (planner, simulator, agent); see fuzz_targets.hpp. The libraries under test are
# instrumented too (coverage + ASan + UBSan).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DEEPBIN_FUZZ=ON needs clang: configure with CC=clang-14 CXX=clang++-14")
endif()
set(DEEPBIN_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
foreach(lib ${DEEPBIN_FUZZ_LIBRARIES} deepbin_geometry deepbin_gripper deepbin_mdp deepbin_policy deepbin_evaluation deepbin_learner)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link ${DEEPBIN_FUZZ_SANITIZERS})
endforeach()

# DEEPBIN_FUZZ_TARGETS: the top-level CMakeLists.txt's list.
foreach(target ${DEEPBIN_FUZZ_TARGETS})
  add_executable(fuzz_${target} fuzz_target.cpp)
  target_compile_definitions(fuzz_${target} PRIVATE DEEPBIN_FUZZ_TARGET="${target}")
  target_include_directories(fuzz_${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer ${DEEPBIN_FUZZ_SANITIZERS})
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer ${DEEPBIN_FUZZ_SANITIZERS})
  target_link_libraries(fuzz_${target} PRIVATE ${DEEPBIN_FUZZ_LIBRARIES})
endforeach()

add_executable(fuzz_make_seed_corpus make_seed_corpus.cpp)
target_compile_definitions(fuzz_make_seed_corpus PRIVATE DEEPBIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(fuzz_make_seed_corpus PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(fuzz_make_seed_corpus PRIVATE ${DEEPBIN_FUZZ_SANITIZERS})
target_link_options(fuzz_make_seed_corpus PRIVATE ${DEEPBIN_FUZZ_SANITIZERS})
target_link_libraries(fuzz_make_seed_corpus PRIVATE ${DEEPBIN_FUZZ_LIBRARIES})
add_custom_target(fuzz_all DEPENDS fuzz_make_seed_corpus)
foreach(target ${DEEPBIN_FUZZ_TARGETS})
  add_dependencies(fuzz_all fuzz_${target})
endforeach()
