# deepbin_planner_service: the planner process's protocol (PlannerServer) without any transport:
# raw pile states in, candidate replies out through a sender; deepbin_planner wires it to LCM.
add_library(deepbin_planner_service STATIC planner_server.cpp)
target_link_libraries(deepbin_planner_service PUBLIC deepbin_planner deepbin_transport deepbin_lcmtypes
                      PRIVATE deepbin_supervisor fmt::fmt spdlog::spdlog)
