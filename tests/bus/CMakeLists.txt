# bus component tests
vcanoid_add_test(frame_test SOURCES frame_test.cc LIBS vcanoid_frame LABELS unit)
vcanoid_add_test(bit_timing_test SOURCES bit_timing_test.cc LIBS vcanoid_bit_timing LABELS unit)
vcanoid_add_test(bus_contract_test SOURCES bus_contract_test.cc
  LIBS vcanoid_channel vcanoid_bus_daemon Threads::Threads LABELS integration)
vcanoid_add_test(lockstep_bus_test SOURCES lockstep_bus_test.cc
  LIBS vcanoid_channel vcanoid_bus_daemon vcanoid_clock Threads::Threads LABELS integration)
vcanoid_add_test(candump_log_test SOURCES candump_log_test.cc LIBS vcanoid_candump_log LABELS unit)
vcanoid_add_test(embedded_bus_test SOURCES embedded_bus_test.cc
  LIBS vcanoid_channel vcanoid_bus_daemon Threads::Threads LABELS integration)
add_dependencies(embedded_bus_test vcanoid-bus)

# The same contract suite on real SocketCAN (vcan0 inside user-mode Linux
# when this kernel has no CAN).
include(${VCANOID_SOURCE_DIR}/tests/vcan/vcan_test.cmake)
vcanoid_add_vcan_test(bus_contract_socketcan
  COMMAND bus_contract_test
  ENV VCANOID_CONTRACT_SPEC=socketcan:vcan0
  IFACES vcan0
  TIMEOUT 300)

vcanoid_add_test(fault_confinement_test SOURCES fault_confinement_test.cc
  LIBS vcanoid_fault_confinement LABELS unit)
# The bus core driven directly: no daemon, no sockets, no processes.
vcanoid_add_test(bus_core_test SOURCES bus_core_test.cc LIBS vcanoid_bus_core LABELS unit)
vcanoid_add_test(bus_faults_test SOURCES bus_faults_test.cc
  LIBS vcanoid_channel vcanoid_bus_daemon vcanoid_bus_control vcanoid_clock nlohmann_json::nlohmann_json
  Threads::Threads LABELS integration)
vcanoid_add_test(socketcand_test SOURCES socketcand_test.cc
  LIBS vcanoid_socketcand_server vcanoid_bus_daemon Threads::Threads LABELS integration)
vcanoid_add_test(bus_robustness_test SOURCES bus_robustness_test.cc
  LIBS vcanoid_channel vcanoid_bus_daemon Threads::Threads LABELS integration)

# Fuzzers (tests/CMakeLists.txt: replayed under gcc, fuzzed under clang with -DVCANOID_FUZZ=ON).
vcanoid_add_fuzzer(candump_log_fuzz SOURCES candump_log_fuzz.cc LIBS vcanoid_candump_log)
vcanoid_add_fuzzer(frame_fuzz SOURCES frame_fuzz.cc LIBS vcanoid_bit_timing)

vcanoid_add_test(bus_bridge_test SOURCES bus_bridge_test.cc
  LIBS vcanoid_bus_bridge vcanoid_bus_daemon Threads::Threads LABELS integration)
# `vcanoid bus bridge` itself: usage errors here, cansend/candump on real vcan
# (inside user-mode Linux) in bus_bridge_cli_vcan; the Bridge class the same
# way in bus_bridge_vcan.
vcanoid_add_test(bus_bridge_cli_test SOURCES bus_bridge_cli_test.cc
  LIBS vcanoid_channel vcanoid_bus_daemon Threads::Threads LABELS integration)
add_dependencies(bus_bridge_cli_test vcanoid)
vcanoid_add_vcan_test(bus_bridge_vcan
  COMMAND bus_bridge_test --gtest_filter=BridgeVcan.*
  ENV VCANOID_BRIDGE_IFACE=vcan0
  IFACES vcan0
  TIMEOUT 240)
vcanoid_add_vcan_test(bus_bridge_cli_vcan
  COMMAND bus_bridge_cli_test --gtest_filter=BridgeCli.CanUtils*
  ENV VCANOID_BRIDGE_IFACE=vcan0
  IFACES vcan0
  TIMEOUT 240)

# python-can (socketcand) with a real vcanoid-joint process in lockstep.
vcanoid_add_test(socketcand_joint_test SOURCES socketcand_joint_test.cc
  LIBS vcanoid_socketcand_server vcanoid_bus_daemon vcanoid_clock vcanoid_protocol Threads::Threads LABELS integration)
add_dependencies(socketcand_joint_test vcanoid-joint)
