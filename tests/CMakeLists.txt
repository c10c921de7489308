add_executable(test_dynamics test_dynamics.cpp)
target_link_libraries(test_dynamics chore_model GTest::gtest_main)
add_test(NAME dynamics COMMAND test_dynamics)

add_executable(test_impedance test_impedance.cpp)
target_include_directories(test_impedance PRIVATE ${CMAKE_SOURCE_DIR}/controller/src)
target_link_libraries(test_impedance chore_control GTest::gtest_main)
add_test(NAME impedance COMMAND test_impedance)

add_executable(test_controller test_controller.cpp ${CMAKE_SOURCE_DIR}/executive/src/alloc_counter.cpp)
target_include_directories(test_controller PRIVATE ${CMAKE_SOURCE_DIR}/executive/src)
target_link_libraries(test_controller chore_control GTest::gtest_main)
add_test(NAME controller COMMAND test_controller)

add_executable(test_cli test_cli.cpp)
target_compile_definitions(test_cli PRIVATE CHORE_BIN="$<TARGET_FILE:chore>" CHORE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(test_cli nlohmann_json::nlohmann_json PkgConfig::LCM GTest::gtest_main)
add_dependencies(test_cli chore)
add_test(NAME cli COMMAND test_cli)
