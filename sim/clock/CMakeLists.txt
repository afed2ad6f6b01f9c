add_library(vcanoid_clock STATIC clock.cc)
target_include_directories(vcanoid_clock PUBLIC ${VCANOID_SOURCE_DIR})
