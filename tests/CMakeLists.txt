add_executable(test_dynamics test_dynamics.cpp)
target_link_libraries(test_dynamics chore_model GTest::gtest_main)
add_test(NAME dynamics COMMAND test_dynamics)
