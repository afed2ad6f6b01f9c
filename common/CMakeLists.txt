# common: OS helpers (time sources, Unix socket addresses) and the one lookup
# for shipped data. The lowest layer: it includes nothing else of vcanoid.
add_library(vcanoid_common STATIC os.cc resource.cc)
target_include_directories(vcanoid_common PUBLIC ${PROJECT_SOURCE_DIR})
