# bus component targets
add_library(vcanoid_frame STATIC frame.cc)
target_include_directories(vcanoid_frame PUBLIC ${PROJECT_SOURCE_DIR})

add_library(vcanoid_bit_timing STATIC bit_timing.cc)
target_link_libraries(vcanoid_bit_timing PUBLIC vcanoid_frame)
