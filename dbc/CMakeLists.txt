# dbc component: DBC parser + runtime codec, E2E protection, code generator,
# and the generated vcanoid protocol library. See docs/dbc.md.

# Runtime DBC parser and signal codec (host and tools; may throw).
add_library(vcanoid_dbc STATIC dbc.cc dbc_writer.cc dbc_check.cc)

# E2E CRC and receiver (firmware core: no exceptions, no heap, no OS headers).
add_library(vcanoid_e2e STATIC e2e.cc)
target_compile_options(vcanoid_e2e PRIVATE -fno-exceptions)

# Code generator: library (testable without the CLI) and the build-time tool.
add_library(vcanoid_dbcgen STATIC dbcgen.cc)
target_link_libraries(vcanoid_dbcgen PUBLIC vcanoid_dbc)
add_executable(vcanoid-dbcgen dbcgen_main.cc)
target_link_libraries(vcanoid-dbcgen PRIVATE vcanoid_dbcgen CLI11::CLI11)

# The robot protocol, generated from vcanoid.dbc at build time.
#   #include "dbc/vcanoid_protocol.h"   namespace vcanoid::protocol
set(VCANOID_PROTOCOL_H "${VCANOID_GENERATED_DIR}/dbc/vcanoid_protocol.h")
set(VCANOID_PROTOCOL_CC "${VCANOID_GENERATED_DIR}/dbc/vcanoid_protocol.cc")
add_custom_command(
  OUTPUT "${VCANOID_PROTOCOL_H}" "${VCANOID_PROTOCOL_CC}"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${VCANOID_GENERATED_DIR}/dbc"
  COMMAND vcanoid-dbcgen "${CMAKE_CURRENT_SOURCE_DIR}/vcanoid.dbc" --strict
          --namespace vcanoid::protocol
          --out-header "${VCANOID_PROTOCOL_H}"
          --out-source "${VCANOID_PROTOCOL_CC}"
          --include dbc/vcanoid_protocol.h
  DEPENDS vcanoid-dbcgen "${CMAKE_CURRENT_SOURCE_DIR}/vcanoid.dbc"
  COMMENT "Generating dbc/vcanoid_protocol.{h,cc} from vcanoid.dbc"
  VERBATIM)
add_library(vcanoid_protocol STATIC "${VCANOID_PROTOCOL_CC}" "${VCANOID_PROTOCOL_H}")
target_include_directories(vcanoid_protocol PUBLIC "${VCANOID_GENERATED_DIR}")
target_link_libraries(vcanoid_protocol PUBLIC vcanoid_e2e)
target_compile_options(vcanoid_protocol PRIVATE -fno-exceptions)

# Worst-case bus load from the DBC and the robot's topology (vcanoid dbc load).
add_library(vcanoid_dbc_load STATIC bus_load.cc)
target_link_libraries(vcanoid_dbc_load PUBLIC vcanoid_dbc vcanoid_robot vcanoid_bit_timing PRIVATE vcanoid_common)

# vcanoid bench dbc: parse time and decode throughput (generated vs runtime).
add_library(vcanoid_dbc_bench STATIC dbc_bench.cc)
target_link_libraries(vcanoid_dbc_bench PUBLIC vcanoid_dbc vcanoid_protocol)
