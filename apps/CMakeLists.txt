# Thin executables wiring the libraries to LCM and the command line. Targets are named
# app_<name> (the libraries own the plain names); the binaries are build/apps/<name>.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/apps)
function(deepbin_app name)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
    add_executable(app_${name} ${name}.cpp)
    set_target_properties(app_${name} PROPERTIES OUTPUT_NAME ${name})
    target_link_libraries(app_${name} PRIVATE ${ARGN} CLI11::CLI11 spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json)
  endif()
endfunction()
deepbin_app(deepbin_sim deepbin_sim_service deepbin_log_replay deepbin_transport deepbin_config deepbin_supervisor deepbin_files)
deepbin_app(deepbin_agent deepbin_agent_core deepbin_transport deepbin_learner deepbin_config deepbin_supervisor)
deepbin_app(deepbin_compare deepbin_evaluation deepbin_config)
deepbin_app(deepbin_bench deepbin_sim deepbin_planner deepbin_gripper deepbin_render deepbin_learner deepbin_rollout deepbin_config)
deepbin_app(deepbin_planner deepbin_planner_service deepbin_planner deepbin_transport deepbin_config deepbin_supervisor)
deepbin_app(deepbin_catalog_tool deepbin_catalog deepbin_gripper deepbin_config)
deepbin_app(deepbin_graspdb deepbin_graspdb deepbin_config)
deepbin_app(deepbin_render deepbin_render deepbin_transport deepbin_config deepbin_supervisor)
# What the launcher's supervisor spawns instead of a child: dies with the launcher, then execs it.
add_executable(deepbin_child_guard deepbin_child_guard.cpp)
# The launcher (build/apps/deepbin): run, eval, train, compare, replay, spy; needs the guard and the apps it starts.
add_executable(deepbin_launcher deepbin.cpp)
set_target_properties(deepbin_launcher PROPERTIES OUTPUT_NAME deepbin)
target_link_libraries(deepbin_launcher PRIVATE deepbin_launcher_core CLI11::CLI11)
add_dependencies(deepbin_launcher deepbin_child_guard app_deepbin_sim app_deepbin_agent app_deepbin_planner
                 app_deepbin_compare app_deepbin_render)
