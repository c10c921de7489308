# The mission executive.
# chore_monitor: its units: the monitor (typed detections from the status, contact and state
# streams), the reaction policy (detection x step -> reaction), coverage (header only), the
# learned world and the mission plan (the chore's template as checked steps). No LCM, plant, controller or planner inside: the messages' types, Eigen, JSON
# and the planner's box type only (tests/test_monitor links it alone).
add_library(chore_monitor STATIC src/monitor.cpp src/policy.cpp src/learned_world.cpp src/mission_plan.cpp)
target_include_directories(chore_monitor PUBLIC include)
target_include_directories(chore_monitor PUBLIC ${CMAKE_SOURCE_DIR}/planner/include ${CMAKE_SOURCE_DIR}/knowledge/include)  # (SceneBox, UsageError)
target_link_libraries(chore_monitor PUBLIC chore_msgs Eigen3::Eigen nlohmann_json::nlohmann_json)

# chore_executive: the mission (plan template -> steps, monitor, reactions, coverage, learned
# world) on an LCM. It talks to the plant, controller and planner through messages only; it
# reads the knowledge base, the home and the planner's map (chore_planner_service), and the
# robot model for kinematics. The plant and the nodes are the chore command's (apps/chore).
add_library(chore_executive STATIC src/mission.cpp src/command.cpp)
target_include_directories(chore_executive PUBLIC include)
target_link_libraries(chore_executive PUBLIC chore_monitor chore_planner_service chore_knowledge chore_model chore_msgs PkgConfig::LCM)
