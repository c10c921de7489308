# The `chore` command: one handler per subcommand, each a thin adapter over the library it
# fronts (executive, planner service, knowledge base, controller); the in-process host that
# steps plant, controller and planner with the executive (sim_host); the simulated world of a
# home (sim_world); the controller's scenarios (sim, sim_thesis); logs (inspect, replay).
find_package(yaml-cpp REQUIRED)
add_library(chore_cli STATIC params.cpp sim.cpp sim_thesis.cpp mission_cmd.cpp cli_util.cpp kb_cmd.cpp kb_import.cpp plan_cmd.cpp
  sim_world.cpp sim_host.cpp faults.cpp jobs.cpp campaign_cmd.cpp home_svg.cpp home_cmd.cpp nodes_cmd.cpp up_cmd.cpp log_reader.cpp inspect.cpp replay.cpp)
target_include_directories(chore_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(chore_cli PUBLIC chore_executive chore_planner_service chore_control chore_knowledge chore_planner nlohmann_json::nlohmann_json yaml-cpp)

add_executable(chore main.cpp bench.cpp bench_planner.cpp alloc_counter.cpp)
target_link_libraries(chore PRIVATE chore_cli chore_planner benchmark::benchmark)
