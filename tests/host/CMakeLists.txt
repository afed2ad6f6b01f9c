vcanoid_add_test(arm_ik_test EXTERNAL SOURCES arm_ik_test.cc LIBS vcanoid_wbc_arm LABELS unit)
vcanoid_add_test(console_parser_test SOURCES console_parser_test.cc LIBS vcanoid_console LABELS unit)
vcanoid_add_test(safety_supervisor_test SOURCES safety_supervisor_test.cc LIBS vcanoid_host LABELS unit)
vcanoid_add_test(can_master_test SOURCES can_master_test.cc LIBS vcanoid_host LABELS unit)
vcanoid_add_test(support_polygon_test SOURCES support_polygon_test.cc LIBS vcanoid_wbc LABELS unit)
vcanoid_add_test(balance_test SOURCES balance_test.cc LIBS vcanoid_wbc LABELS unit)
vcanoid_add_test(fall_detector_test SOURCES fall_detector_test.cc LIBS vcanoid_wbc LABELS unit)
vcanoid_add_test(host_app_test SOURCES host_app_test.cc LIBS vcanoid_host LABELS unit)
vcanoid_add_fuzzer(console_parser_fuzz SOURCES console_parser_fuzz.cc LIBS vcanoid_console)

# The console on a pseudo-terminal: plain-English request, plan, yes/no, steps.
vcanoid_add_test(console_pty_test SOURCES console_pty_test.cc LIBS vcanoid_hil_support util LABELS hil)
add_dependencies(console_pty_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host)
set_tests_properties(console_pty_test PROPERTIES TIMEOUT 600)
vcanoid_add_test(console_script_test SOURCES console_script_test.cc LIBS vcanoid_hil_support vcanoid_voice LABELS hil)
add_dependencies(console_script_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host)
set_tests_properties(console_script_test PROPERTIES TIMEOUT 600)
if(NOT VCANOID_WITH_VOICE)
  # Without the speech engines there is nothing to hear (voice_engines_off.cc).
  set_tests_properties(console_script_test PROPERTIES ENVIRONMENT "GTEST_FILTER=-ConsoleScript.ListenHearsAWavAndRunsThePlan")
endif()
vcanoid_add_test(walk_test SOURCES walk_test.cc LIBS vcanoid_host LABELS unit)
# The reach skill on the whole robot: refusals, and the hand at the point (state log).
vcanoid_add_test(reach_console_test SOURCES reach_console_test.cc LIBS vcanoid_hil_support vcanoid_wbc_arm LABELS hil)
add_dependencies(reach_console_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host)
set_tests_properties(reach_console_test PROPERTIES TIMEOUT 600)

# The safety supervisor's motion caps, frame gate and operator passphrases (docs/safety.md).
vcanoid_add_test(motion_shaping_test SOURCES motion_shaping_test.cc LIBS vcanoid_safety LABELS unit)
vcanoid_add_test(operator_auth_test SOURCES operator_auth_test.cc LIBS vcanoid_safety LABELS unit)
