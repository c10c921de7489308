cmake_minimum_required(VERSION 3.16)
project(chore VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# LCM's generated decoders read doubles through int64_t pointers (lcm_coretypes.h): with strict
# aliasing GCC 12 at -O2 keeps a value-initialized message's zeros (a ctest decodes one)
add_compile_options(-fno-strict-aliasing)

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_program(LCM_GEN lcm-gen REQUIRED)

set(CHORE_DATA_DIR ${CMAKE_SOURCE_DIR})

add_subdirectory(messages)
add_subdirectory(controller)
add_subdirectory(knowledge)
add_subdirectory(planner)
add_subdirectory(executive)
add_subdirectory(apps/chore)

enable_testing()
add_subdirectory(tests)
