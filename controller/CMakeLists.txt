# Robot model and dynamics (Model/Data split), the whole-body controller, and the simulated plant.
add_library(chore_model STATIC src/dynamics.cpp src/urdf_loader.cpp src/home_posture.cpp)
target_include_directories(chore_model PUBLIC include PRIVATE src)
target_compile_definitions(chore_model PRIVATE CHORE_SOURCE_DIR="${CHORE_DATA_DIR}")
target_link_libraries(chore_model PUBLIC Eigen3::Eigen PRIVATE PkgConfig::URDFDOM)

add_library(chore_control STATIC src/controller.cpp src/impedance.cpp src/plant.cpp src/nodes.cpp src/projectors.cpp src/multilevel.cpp src/tasks.cpp src/self_collision.cpp src/wb_tasks.cpp src/planar_benchmarks.cpp)
target_include_directories(chore_control PUBLIC include PRIVATE src)
target_link_libraries(chore_control PUBLIC chore_model chore_msgs)
