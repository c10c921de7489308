# A script test's time limit in seconds; under the sanitizers (CHORE_SANITIZE, scripts/sanitize)
# everything runs several times slower, and the limit with it (the replay test took over 400 s).
function(chore_test_timeout name seconds)
  if(CHORE_SANITIZE)
    math(EXPR seconds "${seconds} * 8")
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${seconds})
endfunction()

add_executable(test_dynamics test_dynamics.cpp)
target_link_libraries(test_dynamics chore_control GTest::gtest_main)
add_test(NAME dynamics COMMAND test_dynamics)

add_executable(test_impedance test_impedance.cpp)
target_include_directories(test_impedance PRIVATE ${CMAKE_SOURCE_DIR}/controller/src)
target_link_libraries(test_impedance chore_control GTest::gtest_main)
add_test(NAME impedance COMMAND test_impedance)

add_executable(test_controller test_controller.cpp ${CMAKE_SOURCE_DIR}/apps/chore/alloc_counter.cpp)
target_include_directories(test_controller PRIVATE ${CMAKE_SOURCE_DIR}/apps/chore)
target_link_libraries(test_controller chore_control GTest::gtest_main)
add_test(NAME controller COMMAND test_controller)

# the executive's monitor and reaction policy alone: no LCM, plant, controller or planner
add_executable(test_monitor test_monitor.cpp)
target_link_libraries(test_monitor chore_monitor GTest::gtest_main)
add_test(NAME monitor COMMAND test_monitor)

add_executable(test_cli test_cli.cpp)
target_compile_definitions(test_cli PRIVATE CHORE_BIN="$<TARGET_FILE:chore>" CHORE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(test_cli nlohmann_json::nlohmann_json PkgConfig::LCM GTest::gtest_main)
add_dependencies(test_cli chore)
add_test(NAME cli COMMAND test_cli)

find_package(SQLite3 REQUIRED)
add_executable(test_knowledge test_knowledge.cpp)
target_compile_definitions(test_knowledge PRIVATE CHORE_BIN="$<TARGET_FILE:chore>" CHORE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(test_knowledge chore_knowledge SQLite::SQLite3 GTest::gtest_main)
add_dependencies(test_knowledge chore)
add_test(NAME knowledge COMMAND test_knowledge)

add_executable(test_planner test_planner.cpp)
target_compile_definitions(test_planner PRIVATE CHORE_BIN="$<TARGET_FILE:chore>" CHORE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
target_include_directories(test_planner PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(test_planner chore_planner ${OCTOMAP_LIBRARIES} nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(test_planner chore)
add_test(NAME planner COMMAND test_planner)
add_executable(test_scanned_maps test_scanned_maps.cpp)
target_compile_definitions(test_scanned_maps PRIVATE CHORE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}" CHORE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_include_directories(test_scanned_maps PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(test_scanned_maps chore_planner ${OCTOMAP_LIBRARIES} GTest::gtest_main)
add_test(NAME scanned_maps COMMAND test_scanned_maps)

add_executable(test_service test_service.cpp)
target_compile_definitions(test_service PRIVATE CHORE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}" CHORE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(test_service chore_cli GTest::gtest_main)
add_test(NAME service COMMAND test_service)

add_executable(test_projectors test_projectors.cpp)
target_link_libraries(test_projectors chore_control GTest::gtest_main)
add_test(NAME projectors COMMAND test_projectors)

add_executable(test_hierarchy_planar test_hierarchy_planar.cpp)
target_link_libraries(test_hierarchy_planar chore_control GTest::gtest_main)
add_test(NAME hierarchy_planar COMMAND test_hierarchy_planar)

add_executable(test_multilevel_planar test_multilevel_planar.cpp)
target_link_libraries(test_multilevel_planar chore_control GTest::gtest_main)
add_test(NAME multilevel_planar COMMAND test_multilevel_planar)

add_executable(test_tasks test_tasks.cpp)
target_link_libraries(test_tasks chore_control GTest::gtest_main)
add_test(NAME tasks COMMAND test_tasks)
add_executable(test_wholebody test_wholebody.cpp ${CMAKE_SOURCE_DIR}/apps/chore/alloc_counter.cpp)
target_include_directories(test_wholebody PRIVATE ${CMAKE_SOURCE_DIR}/apps/chore)
target_link_libraries(test_wholebody chore_control GTest::gtest_main)
add_test(NAME wholebody COMMAND test_wholebody)

# the controller's own task objects (controller/src/wb_tasks.cpp): torque = -grad V, damping
add_executable(test_wb_tasks test_wb_tasks.cpp)
target_include_directories(test_wb_tasks PRIVATE ${CMAKE_SOURCE_DIR}/controller/src)
target_link_libraries(test_wb_tasks chore_control GTest::gtest_main)
add_test(NAME wb_tasks COMMAND test_wb_tasks)

add_executable(test_scenarios test_scenarios.cpp)
target_compile_definitions(test_scenarios PRIVATE CHORE_BIN="$<TARGET_FILE:chore>" CHORE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(test_scenarios nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(test_scenarios chore)
add_test(NAME scenarios COMMAND test_scenarios)

add_executable(test_mission test_mission.cpp)
target_compile_definitions(test_mission PRIVATE CHORE_BIN="$<TARGET_FILE:chore>" CHORE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}" CHORE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(test_mission chore_msgs nlohmann_json::nlohmann_json PkgConfig::LCM GTest::gtest_main)
add_dependencies(test_mission chore)
add_test(NAME mission COMMAND test_mission)

# controller, plant, planner and executive as separate processes in a network namespace
add_test(NAME multiprocess COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/multiprocess.sh $<TARGET_FILE:chore> ${CMAKE_CURRENT_BINARY_DIR}/multiprocess)
# alone: its processes talk UDP and race the wall clock (lcm-logger dropped early events, a
# "stop" was answered idle) when the long mission test loaded the second core
set_tests_properties(multiprocess PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
chore_test_timeout(multiprocess 300)
# chore up / chore send / chore down in a network namespace: a mission, nothing left behind
add_test(NAME up COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/up.sh $<TARGET_FILE:chore> ${CMAKE_CURRENT_BINARY_DIR}/up)
set_tests_properties(up PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
chore_test_timeout(up 300)

# chore inspect on a mission log, damaged logs, the HTML report rendered in headless Chromium
add_test(NAME report COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/report.sh $<TARGET_FILE:chore> ${CMAKE_CURRENT_BINARY_DIR}/report)
set_tests_properties(report PROPERTIES SKIP_RETURN_CODE 77)
chore_test_timeout(report 300)

# the Python (and, where javac and lcm.jar are, Java) LCM types decode a mission log
if(TARGET chore_msgs_java)
  set(CHORE_MSG_JAR ${CMAKE_BINARY_DIR}/messages/chore_msgs.jar)
else()
  set(CHORE_MSG_JAR "")
endif()
add_test(NAME lcm_types COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lcm_types.sh $<TARGET_FILE:chore> ${CMAKE_BINARY_DIR}/messages/python
         "${CHORE_MSG_JAR}" ${CMAKE_CURRENT_BINARY_DIR}/lcm_types)
chore_test_timeout(lcm_types 120)

# chore replay --check and chore diff on mission logs
add_test(NAME replay COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/replay.sh $<TARGET_FILE:chore> ${CMAKE_CURRENT_BINARY_DIR}/replay)
chore_test_timeout(replay 400)

add_executable(test_homes test_homes.cpp)
target_compile_definitions(test_homes PRIVATE CHORE_BIN="$<TARGET_FILE:chore>" CHORE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}" CHORE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(test_homes chore_knowledge nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(test_homes chore)
add_test(NAME homes COMMAND test_homes)

add_executable(test_wire test_wire.cpp)
target_compile_definitions(test_wire PRIVATE CHORE_MESSAGES_DIR="${CMAKE_SOURCE_DIR}/messages")
target_link_libraries(test_wire chore_msgs GTest::gtest_main)
add_test(NAME wire COMMAND test_wire)

add_executable(test_bus test_bus.cpp)
target_link_libraries(test_bus chore_msgs GTest::gtest_main)
add_test(NAME bus COMMAND test_bus)

# chore campaign --slurm through a one-node Slurm cluster the test starts (skipped without Slurm
# or root)
add_test(NAME slurm COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm.sh $<TARGET_FILE:chore> ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/slurm)
set_tests_properties(slurm PROPERTIES SKIP_RETURN_CODE 77)
chore_test_timeout(slurm 300)

# every fuzz harness a few seconds on its seed corpus (scripts/fuzz; skipped without clang)
add_test(NAME fuzz_smoke COMMAND sh -c "command -v clang++ >/dev/null || exit 77; exec '${CMAKE_SOURCE_DIR}/scripts/fuzz' 3")
set_tests_properties(fuzz_smoke PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
chore_test_timeout(fuzz_smoke 1800)
