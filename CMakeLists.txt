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

# Sanitizer builds (scripts/fuzz, scripts/sanitize), in a build folder of their own:
# CHORE_SANITIZE: AddressSanitizer and UndefinedBehaviorSanitizer on everything (the tests run so);
# CHORE_FUZZ: the same with libFuzzer's instrumentation (clang) and the harnesses of tests/fuzz.
option(CHORE_SANITIZE "ASan and UBSan on every target" OFF)
option(CHORE_FUZZ "libFuzzer harnesses (clang), with ASan and UBSan" OFF)
if(CHORE_SANITIZE OR CHORE_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
  # Eigen stops trusting malloc's 16-byte alignment when GCC defines __SANITIZE_ADDRESS__ and
  # allocates with its own offset scheme, while Debian's OMPL, FCL and OctoMap were built with
  # plain malloc/free: a matrix our copy of Eigen allocates and OMPL frees is a "bad free" (OMPL's
  # default projection, destroyed with its state space). ASan's malloc is 16-byte aligned.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12's vptr check misreads LCM's untyped subscription callback (a call through a pointer
    # to member, lcm-cpp-impl.hpp:108) on every message; clang's check passes the same code.
    add_compile_options(-fno-sanitize=vptr)
  endif()
endif()
if(CHORE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CHORE_FUZZ needs clang (CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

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
if(CHORE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
