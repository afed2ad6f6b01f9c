# bus component targets
add_library(vcanoid_frame STATIC frame.cc)

add_library(vcanoid_bit_timing STATIC bit_timing.cc)
target_link_libraries(vcanoid_bit_timing PUBLIC vcanoid_frame)

# The only target that includes the kernel CAN headers.
add_library(vcanoid_socketcan STATIC socketcan_channel.cc)
target_link_libraries(vcanoid_socketcan PUBLIC vcanoid_frame)

# Wire protocol shared by the embedded channel and the daemon.
add_library(vcanoid_embedded_protocol STATIC embedded_protocol.cc)
target_link_libraries(vcanoid_embedded_protocol PUBLIC vcanoid_frame)

add_library(vcanoid_embedded_channel STATIC embedded_channel.cc)
target_link_libraries(vcanoid_embedded_channel PUBLIC vcanoid_embedded_protocol vcanoid_bit_timing PRIVATE vcanoid_common)

# open_channel(): the spec factory over every backend.
add_library(vcanoid_channel STATIC channel.cc)
target_link_libraries(vcanoid_channel PUBLIC vcanoid_socketcan vcanoid_embedded_channel)

# CAN fault confinement (TEC/REC, states) and its SocketCAN error frames.
add_library(vcanoid_fault_confinement STATIC fault_confinement.cc)
target_link_libraries(vcanoid_fault_confinement PUBLIC vcanoid_frame)

# The embedded bus as a pure simulator: queues, arbitration, timing, fault
# confinement, injected faults, statistics. No sockets, OS headers or JSON
# (tests/bus/bus_core_test.cc checks its includes).
add_library(vcanoid_bus_core STATIC bus_core.cc)
target_link_libraries(vcanoid_bus_core PUBLIC vcanoid_bit_timing vcanoid_fault_confinement)

# The embedded bus daemon (sockets, clock, control) around the core, and its executable.
add_library(vcanoid_bus_daemon STATIC embedded_bus.cc)
target_link_libraries(vcanoid_bus_daemon PUBLIC vcanoid_bus_core vcanoid_embedded_protocol vcanoid_clock
  PRIVATE vcanoid_common nlohmann_json::nlohmann_json)

# Client of the daemon's control messages (vcanoid bus stats / fault).
add_library(vcanoid_bus_control STATIC bus_control.cc)
target_link_libraries(vcanoid_bus_control PUBLIC vcanoid_embedded_protocol PRIVATE vcanoid_common)

# socketcand endpoint (vcanoid bus socketcand).
add_library(vcanoid_socketcand_server STATIC socketcand.cc)
target_link_libraries(vcanoid_socketcand_server PUBLIC vcanoid_channel PRIVATE vcanoid_common)

# vcanoid bench bus.
add_library(vcanoid_bus_bench STATIC bus_bench.cc)
target_link_libraries(vcanoid_bus_bench PUBLIC vcanoid_bus_daemon vcanoid_channel Threads::Threads PRIVATE vcanoid_common)

add_executable(vcanoid-bus bus_main.cc)
target_link_libraries(vcanoid-bus PRIVATE vcanoid_bus_daemon CLI11::CLI11)

add_library(vcanoid_candump_log STATIC candump_log.cc)
target_link_libraries(vcanoid_candump_log PUBLIC vcanoid_frame PRIVATE vcanoid_common)
# vcanoid bus bridge: forwards between two channels (embedded bus <-> SocketCAN).
add_library(vcanoid_bus_bridge STATIC bridge.cc)
target_link_libraries(vcanoid_bus_bridge PUBLIC vcanoid_channel)
