# CAN trace formats: candump, ASC, BLF, pcap, pcapng, CSV (bus/trace/trace.h).
find_package(ZLIB REQUIRED)
add_library(vcanoid_trace STATIC trace.cc asc.cc blf.cc pcap.cc)
target_link_libraries(vcanoid_trace PUBLIC vcanoid_candump_log vcanoid_frame PRIVATE ZLIB::ZLIB)
