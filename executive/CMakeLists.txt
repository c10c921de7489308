# The `chore` command. The executive proper (missions, replanning) lands here too.
find_package(yaml-cpp REQUIRED)
# The executive's units: the monitor (typed detections from the status streams) and the
# reaction policy. No LCM, plant, controller or planner: messages' types and Eigen only.
add_library(chore_executive STATIC src/monitor.cpp src/policy.cpp)
target_include_directories(chore_executive PUBLIC include)
target_link_libraries(chore_executive PUBLIC chore_msgs Eigen3::Eigen nlohmann_json::nlohmann_json)

add_library(chore_cli STATIC src/params.cpp src/sim.cpp src/sim_thesis.cpp src/mission.cpp src/cli_util.cpp src/kb_cmd.cpp src/plan_cmd.cpp
  src/sim_world.cpp src/home_svg.cpp src/home_cmd.cpp src/nodes_cmd.cpp src/log_reader.cpp src/inspect.cpp src/replay.cpp)
target_include_directories(chore_cli PUBLIC src)
target_link_libraries(chore_cli PUBLIC chore_executive chore_planner_service chore_control chore_knowledge chore_planner nlohmann_json::nlohmann_json yaml-cpp)

add_executable(chore src/main.cpp src/bench.cpp src/alloc_counter.cpp)
target_link_libraries(chore PRIVATE chore_cli chore_planner benchmark::benchmark)
