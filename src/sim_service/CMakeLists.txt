# deepbin_sim_service: the simulator process's protocol (SimServer) without any transport: decoded
# actions in, the messages to publish out through an outbox; deepbin_sim wires it to LCM.
add_library(deepbin_sim_service STATIC sim_server.cpp)
target_link_libraries(deepbin_sim_service PUBLIC deepbin_sim deepbin_transport deepbin_lcmtypes
                      PRIVATE deepbin_supervisor fmt::fmt spdlog::spdlog)
