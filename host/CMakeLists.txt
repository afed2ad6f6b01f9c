# The host: CAN master, safety supervisor, console.
find_library(READLINE_LIBRARY readline REQUIRED)

add_library(vcanoid_console STATIC console_parser.cc)
target_include_directories(vcanoid_console PUBLIC ${VCANOID_SOURCE_DIR})

add_library(vcanoid_host STATIC safety_supervisor.cc can_master.cc host_app.cc firmware_update.cc)
target_link_libraries(vcanoid_host PUBLIC vcanoid_console vcanoid_robot vcanoid_protocol vcanoid_e2e
  vcanoid_firmware_core
  vcanoid_channel vcanoid_candump_log vcanoid_clock ${READLINE_LIBRARY})

add_executable(vcanoid-host host_main.cc)
target_link_libraries(vcanoid-host PRIVATE vcanoid_host CLI11::CLI11)
add_subdirectory(language)
