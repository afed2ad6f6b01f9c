# CAN trace library tests (bus/trace)
vcanoid_add_test(trace_test SOURCES trace_test.cc LIBS vcanoid_trace LABELS unit)
target_include_directories(trace_test PRIVATE ${VCANOID_SOURCE_DIR})
