# Scene maps (OctoMap), robot-vs-map collision (FCL behind a 2-D broadphase), OMPL base paths.
find_package(ompl REQUIRED)
find_package(octomap REQUIRED)
pkg_check_modules(FCL REQUIRED IMPORTED_TARGET fcl)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)  # base placement scores its candidates on two threads
add_library(chore_planner STATIC src/map.cpp src/base_planner.cpp src/tool_paths.cpp)
target_include_directories(chore_planner PUBLIC include PRIVATE ${OMPL_INCLUDE_DIRS} ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(chore_planner PRIVATE CHORE_SOURCE_DIR="${CHORE_DATA_DIR}")
target_link_libraries(chore_planner PUBLIC Eigen3::Eigen chore_model PRIVATE ${OMPL_LIBRARIES} ${OCTOMAP_LIBRARIES} PkgConfig::FCL ZLIB::ZLIB nlohmann_json::nlohmann_json Threads::Threads)
