# deepbin: learning to clear a deep bin of piled items (ODE physics, FCL planning,
# Eigen Q-learning, LCM between processes). One library per src/ folder, dependencies
# one way: geometry <- catalog <- gripper; mdp (plain structs) <- sim, planner (<- graspdb), render,
# learner; transport (LCM edge, mdp only) <- log_replay, sim_service, planner_service (the sim's and
# planner's protocols without LCM); rollout (in-process episodes) <- python (the Gymnasium
# environment); supervisor (child processes, no LCM; the apps announce readiness through it) <-
# launcher (what apps/deepbin runs). docs/usage.md "Source layout" has the whole map.
cmake_minimum_required(VERSION 3.22)
project(deepbin LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The libraries are linked into the Python module (a shared object) as well.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(Qhull REQUIRED)
find_package(assimp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(GTest REQUIRED)
find_package(Java COMPONENTS Development REQUIRED)
include(UseJava)
find_package(fcl REQUIRED)
find_package(Boost 1.74 REQUIRED)  # header-only: Boost.Math's Student-t
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
pkg_check_modules(CCD REQUIRED IMPORTED_TARGET ccd)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
pkg_check_modules(TINYXML2 REQUIRED IMPORTED_TARGET tinyxml2)

# Libraries in dependency order (each uses only those above it); apps and tests last.
add_subdirectory(lcmtypes)
add_subdirectory(src/common)
add_subdirectory(src/files)
add_subdirectory(src/supervisor)
add_subdirectory(src/geometry)
add_subdirectory(src/catalog)
add_subdirectory(src/gripper)
add_subdirectory(src/mdp)
add_subdirectory(src/sim)
add_subdirectory(src/graspdb)
add_subdirectory(src/planner)
add_subdirectory(src/render)
add_subdirectory(src/policy)
add_subdirectory(src/evaluation)
add_subdirectory(src/learner)
add_subdirectory(src/config)
add_subdirectory(src/agent)
add_subdirectory(src/rollout)
add_subdirectory(src/transport)
add_subdirectory(src/log_replay)
add_subdirectory(src/sim_service)
add_subdirectory(src/planner_service)
# The libFuzzer targets of fuzz/ (= fuzz/corpus/<name>/): built there with -DDEEPBIN_FUZZ=ON,
# run by `deepbin fuzz` (src/launcher), which knows them by this list.
set(DEEPBIN_FUZZ_TARGETS pile_state grasp_candidates grasp_action step_result sim_info mesh_obj mesh_stl mesh_ply urdf
    config planner_state sim_action agent_messages)
# What the fuzz targets (and their regression test) link: the decoders and loaders, and the
# consumers past them (planner, simulator, agent).
set(DEEPBIN_FUZZ_LIBRARIES deepbin_transport deepbin_catalog deepbin_config deepbin_graspdb deepbin_planner
    deepbin_planner_service deepbin_sim deepbin_agent_core)
add_subdirectory(src/launcher)
add_subdirectory(apps)
option(DEEPBIN_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang; ./deepbin fuzz)" OFF)
if(DEEPBIN_FUZZ)
  add_subdirectory(fuzz)
endif()

enable_testing()
add_subdirectory(tests)
# The Python package (python/): pybind11 module, lcm-gen Python types, its tests.
option(DEEPBIN_PYTHON "Build the Python package in python/ (needs pybind11-dev and Python headers)" ON)
if(DEEPBIN_PYTHON)
  add_subdirectory(python)
endif()
