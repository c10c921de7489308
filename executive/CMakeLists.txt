# The `chore` command. The executive proper (missions, replanning) lands here too.
add_library(chore_cli STATIC src/params.cpp src/sim.cpp)
target_include_directories(chore_cli PUBLIC src)
target_link_libraries(chore_cli PUBLIC chore_control nlohmann_json::nlohmann_json)

add_executable(chore src/main.cpp src/bench.cpp src/alloc_counter.cpp)
target_link_libraries(chore PRIVATE chore_cli benchmark::benchmark)
