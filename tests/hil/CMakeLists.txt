add_library(vcanoid_hil_support STATIC hil_support.cc)
target_link_libraries(vcanoid_hil_support PUBLIC vcanoid_candump_log vcanoid_robot vcanoid_protocol vcanoid_trace
  vcanoid_dbc_load vcanoid_common vcanoid_safety_judge)
target_compile_definitions(vcanoid_hil_support PRIVATE VCANOID_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")

# Runs commands at virtual times of a running robot (run_up_with sidecars).
add_executable(hil-at hil_at.cc)
target_link_libraries(hil-at PRIVATE vcanoid_clock)

vcanoid_add_test(robot_hil_test SOURCES robot_hil_test.cc LIBS vcanoid_hil_support vcanoid_channel LABELS hil)
# The robot's processes must be built before the test runs them.
add_dependencies(robot_hil_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host hil-at)
set_tests_properties(robot_hil_test PROPERTIES TIMEOUT 900)

# Tests 1, 2 and 4 of the walking skeleton on real vcan: every robot bus on
# its own vcan interface (inside user-mode Linux when this kernel has no CAN).
include(${VCANOID_SOURCE_DIR}/tests/vcan/vcan_test.cmake)
vcanoid_add_vcan_test(robot_hil_on_vcan
  COMMAND robot_hil_test
    --gtest_filter=RobotHil.AllJointsReachOperationalWithinOneSecond:RobotHil.KneeReachesItsTargetWithinOneSecond:RobotHil.KillingTheHostMakesEveryJointSafeWithin50ms:RobotHil.MissingSocketCanInterfaceSaysWhatToDo
  ENV VCANOID_HIL_BACKEND=vcan
  IFACES vcan0,vcan1,vcan2,vcan3
  MEM 2G
  TIMEOUT 1500)

# SAFE after a fall comes to rest on every robot (docs/robot.md: protective gains).
vcanoid_add_test(safe_stability_hil_test EXTERNAL SOURCES safe_stability_hil_test.cc LIBS vcanoid_hil_support LABELS hil)
add_dependencies(safe_stability_hil_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host)
set_tests_properties(safe_stability_hil_test PROPERTIES TIMEOUT 900)

# The host's supervision of node states (docs/host.md, "Node supervision").
vcanoid_add_test(robot_hil_supervision_test SOURCES robot_hil_supervision_test.cc LIBS vcanoid_hil_support LABELS hil)
add_dependencies(robot_hil_supervision_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host hil-at)
set_tests_properties(robot_hil_supervision_test PROPERTIES TIMEOUT 900)
# The user's reproduction on vcan in user-mode Linux: can-utils cansend of
# an NMT STOP to the left knee, from outside vcanoid.
vcanoid_add_vcan_test(robot_hil_supervision_on_vcan
  COMMAND robot_hil_supervision_test --gtest_filter=RobotHilSupervision.ForeignNmtStopOfTheLeftKneeIsReportedAndStopsTheBody
  ENV VCANOID_HIL_BACKEND=vcan
  IFACES vcan0,vcan1,vcan2,vcan3
  MEM 2G
  TIMEOUT 900)

# The body sensors on CAN: frames, decoding, and the host's reaction to a
# silent or stuck IMU (docs/host.md, "Sensor supervision").
vcanoid_add_test(sensor_hil_test SOURCES sensor_hil_test.cc LIBS vcanoid_hil_support vcanoid_dbc LABELS hil)
add_dependencies(sensor_hil_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host)
set_tests_properties(sensor_hil_test PROPERTIES TIMEOUT 600)
vcanoid_add_vcan_test(sensor_hil_on_vcan
  COMMAND sensor_hil_test --gtest_filter=SensorHil.ASilentImuStopsTheRobotUnderControl
  ENV VCANOID_HIL_BACKEND=vcan
  IFACES vcan0,vcan1,vcan2,vcan3
  MEM 2G
  TIMEOUT 900)

# Standing balance on the host (docs/control.md).
vcanoid_add_test(balance_hil_test EXTERNAL SOURCES balance_hil_test.cc LIBS vcanoid_hil_support LABELS hil)
add_dependencies(balance_hil_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host)
set_tests_properties(balance_hil_test PROPERTIES TIMEOUT 600)

# The safety supervisor on the whole robot: every host frame admitted, jumps
# shaped, privileged actions refused without a login (docs/safety.md).
vcanoid_add_test(safety_hil_test SOURCES safety_hil_test.cc LIBS vcanoid_hil_support vcanoid_dbc_load vcanoid_safety LABELS hil)
add_dependencies(safety_hil_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host)
set_tests_properties(safety_hil_test PROPERTIES TIMEOUT 900)

# Fall protection and the stop categories (docs/safety.md).
vcanoid_add_test(fall_stop_hil_test SOURCES fall_stop_hil_test.cc LIBS vcanoid_hil_support LABELS hil)
add_dependencies(fall_stop_hil_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host)
set_tests_properties(fall_stop_hil_test PROPERTIES TIMEOUT 900)
