# CAN trace formats: candump, ASC, BLF, pcap, pcapng, CSV (trace/trace.h).
find_package(ZLIB REQUIRED)
add_library(vcanoid_trace STATIC trace.cc asc.cc blf.cc pcap.cc)
target_link_libraries(vcanoid_trace PUBLIC vcanoid_candump_log vcanoid_frame PRIVATE ZLIB::ZLIB)
# Replay onto live buses (trace/replay.h): lockstep, paced, SocketCAN.
add_library(vcanoid_trace_replay STATIC replay.cc)
target_link_libraries(vcanoid_trace_replay PUBLIC vcanoid_trace vcanoid_channel PRIVATE vcanoid_clock vcanoid_common)
# Signal-level decode and diff through a DBC (trace/signals.h).
add_library(vcanoid_trace_signals STATIC signals.cc)
target_link_libraries(vcanoid_trace_signals PUBLIC vcanoid_trace vcanoid_dbc PRIVATE nlohmann_json::nlohmann_json)
# PNG plots of bus load and signals (trace/plot.h).
add_library(vcanoid_trace_plot STATIC plot.cc)
target_include_directories(vcanoid_trace_plot PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vcanoid_trace_plot PUBLIC vcanoid_trace_signals PRIVATE ${OpenCV_LIBS})
# Bus load per window of a trace (trace/load.h), for `trace stats`.
add_library(vcanoid_trace_load STATIC load.cc)
target_link_libraries(vcanoid_trace_load PUBLIC vcanoid_trace vcanoid_bit_timing)
