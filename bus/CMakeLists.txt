# bus component targets
add_library(vcanoid_frame STATIC frame.cc)
target_include_directories(vcanoid_frame PUBLIC ${PROJECT_SOURCE_DIR})
