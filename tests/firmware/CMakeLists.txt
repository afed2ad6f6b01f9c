vcanoid_add_test(joint_firmware_test
  SOURCES joint_firmware_test.cc
  LIBS vcanoid_firmware_core
  LABELS unit)
