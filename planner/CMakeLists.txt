# Scene maps (OctoMap), robot-vs-map collision (FCL behind a 2-D broadphase), OMPL base paths.
find_package(ompl REQUIRED)
find_package(octomap REQUIRED)
pkg_check_modules(FCL REQUIRED IMPORTED_TARGET fcl)
find_package(Threads REQUIRED)  # base placement scores its candidates on two threads
add_library(chore_planner STATIC src/map.cpp src/base_planner.cpp src/tool_paths.cpp src/scan.cpp)
target_include_directories(chore_planner PUBLIC include PRIVATE ${OMPL_INCLUDE_DIRS} ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(chore_planner PRIVATE CHORE_SOURCE_DIR="${CHORE_DATA_DIR}")
target_link_libraries(chore_planner PUBLIC Eigen3::Eigen chore_model PRIVATE ${OMPL_LIBRARIES} ${OCTOMAP_LIBRARIES} PkgConfig::FCL nlohmann_json::nlohmann_json Threads::Threads)

# The planner as a service: plan requests answered on the LCM in a home (its file, belief and
# learned boxes) with the knowledge base's chores; the home's objects and stand poses for the
# executive. (The chore command's `plan` and `scene` front it.)
add_library(chore_planner_service STATIC src/home_world.cpp src/plan_api.cpp src/planner_service.cpp src/cpus.cpp)
target_include_directories(chore_planner_service PUBLIC include)
target_compile_definitions(chore_planner_service PRIVATE CHORE_SOURCE_DIR="${CHORE_DATA_DIR}")
target_link_libraries(chore_planner_service PUBLIC chore_planner chore_knowledge chore_control chore_msgs nlohmann_json::nlohmann_json PkgConfig::LCM)
