# Robot model and dynamics (Model/Data split), the whole-body controller, and the simulated plant.
add_library(chore_model STATIC src/dynamics.cpp src/urdf_loader.cpp)
target_include_directories(chore_model PUBLIC include PRIVATE src)
target_compile_definitions(chore_model PRIVATE CHORE_SOURCE_DIR="${CHORE_DATA_DIR}")
target_link_libraries(chore_model PUBLIC Eigen3::Eigen PRIVATE PkgConfig::URDFDOM)
