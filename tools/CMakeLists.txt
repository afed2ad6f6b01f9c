# Library code behind the vcanoid command (cli/: a short main per subcommand).
# Kernel vcan interfaces over rtnetlink (vcanoid vcan ...).
add_library(vcanoid_vcan STATIC vcan.cc)

# The launcher (vcanoid up) and the recorder (vcanoid trace record).
add_library(vcanoid_tools STATIC launcher.cc recorder.cc)
target_link_libraries(vcanoid_tools PUBLIC vcanoid_fault_specs vcanoid_urdf vcanoid_robot vcanoid_channel vcanoid_candump_log vcanoid_clock
  vcanoid_vcan vcanoid_common vcanoid_trace vcanoid_bus_daemon)

# vcanoid bench cli: start-up time of commands against /bin/true.
add_library(vcanoid_startup_bench STATIC startup_bench.cc)
target_link_libraries(vcanoid_startup_bench PRIVATE vcanoid_common)

add_subdirectory(cli)
set(VCANOID_CLI_TOOLS "${VCANOID_CLI_TOOLS}" PARENT_SCOPE)
