# The joint firmware image.
#   vcanoid_firmware_core : header-only core (no OS headers, no heap, no exceptions)
#   vcanoid_sim_hal       : the simulator-backed HAL (platform backend)
#   vcanoid-joint         : the image, one process per joint
add_library(vcanoid_firmware_core INTERFACE)
target_link_libraries(vcanoid_firmware_core INTERFACE vcanoid_protocol vcanoid_e2e)

add_library(vcanoid_sim_hal STATIC platform/sim_hal.cc platform/drive_model.cc)
target_link_libraries(vcanoid_sim_hal PUBLIC vcanoid_firmware_core vcanoid_channel vcanoid_clock)

add_executable(vcanoid-joint platform/joint_main.cc)
target_link_libraries(vcanoid-joint PRIVATE vcanoid_sim_hal CLI11::CLI11)

# The body sensor image (IMU, foot force/torque), one process per sensor.
add_executable(vcanoid-sensor platform/sensor_main.cc)
target_link_libraries(vcanoid-sensor PRIVATE vcanoid_sim_hal CLI11::CLI11)
