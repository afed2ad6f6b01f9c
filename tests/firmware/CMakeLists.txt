vcanoid_add_test(joint_firmware_test
  SOURCES joint_firmware_test.cc
  LIBS vcanoid_firmware_core
  LABELS unit)
vcanoid_add_test(sensor_firmware_test
  SOURCES sensor_firmware_test.cc
  LIBS vcanoid_firmware_core
  LABELS unit)
vcanoid_add_test(drive_state_test
  SOURCES drive_state_test.cc
  LIBS vcanoid_firmware_core
  LABELS unit)
# The parts of the core on their own: NMT, the control laws, the parameters.
vcanoid_add_test(nmt_test
  SOURCES nmt_test.cc
  LIBS vcanoid_firmware_core
  LABELS unit)
vcanoid_add_test(control_law_test
  SOURCES control_law_test.cc
  LIBS vcanoid_firmware_core
  LABELS unit)
# Reads docs/firmware.md's parameter table and checks it against params.h.
vcanoid_add_test(param_table_test
  SOURCES param_table_test.cc
  LIBS vcanoid_firmware_core
  LABELS unit)
# Compiled without exceptions; counts heap allocations; scans firmware/core.
vcanoid_add_test(firmware_discipline_test
  SOURCES firmware_discipline_test.cc
  LIBS vcanoid_firmware_core
  LABELS unit)
# operator new/delete are replaced with malloc/free, which GCC cannot see through.
target_compile_options(firmware_discipline_test PRIVATE -fno-exceptions -Wno-mismatched-new-delete)
# Closed loop against the drive model: slower, label integration.
vcanoid_add_test(closed_loop_test
  SOURCES closed_loop_test.cc
  LIBS vcanoid_sim_hal
  LABELS integration)
vcanoid_add_test(sim_hal_flash_test
  SOURCES sim_hal_flash_test.cc
  LIBS vcanoid_sim_hal
  LABELS unit)
vcanoid_add_test(firmware_hil_test
  SOURCES firmware_hil_test.cc
  LIBS vcanoid_hil_support vcanoid_channel vcanoid_safety
  LABELS hil)
add_dependencies(firmware_hil_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host)
set_tests_properties(firmware_hil_test PROPERTIES TIMEOUT 300)
# Firmware update: ISO-TP, the image header, the update flow in the core.
vcanoid_add_test(isotp_test
  SOURCES isotp_test.cc
  LIBS vcanoid_firmware_core
  LABELS unit)
vcanoid_add_test(fw_image_test
  SOURCES fw_image_test.cc
  LIBS vcanoid_firmware_core
  LABELS unit)
vcanoid_add_test(firmware_update_test
  SOURCES firmware_update_test.cc
  LIBS vcanoid_firmware_core
  LABELS unit)
# ISO-TP receiver and image checks, fed arbitrary frame streams.
vcanoid_add_fuzzer(isotp_image_fuzz
  SOURCES isotp_image_fuzz.cc
  LIBS vcanoid_firmware_core)
