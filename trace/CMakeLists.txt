# CAN trace formats: candump, ASC, BLF, pcap, pcapng, CSV (trace/trace.h).
find_package(ZLIB REQUIRED)
add_library(vcanoid_trace STATIC trace.cc asc.cc blf.cc pcap.cc)
target_link_libraries(vcanoid_trace PUBLIC vcanoid_candump_log vcanoid_frame PRIVATE vcanoid_common ZLIB::ZLIB)
# Recording several buses into one file, in epoch time and one time order
# (trace/bus_recording.h): the recorder's and the host console's.
add_library(vcanoid_bus_recording STATIC bus_recording.cc)
target_link_libraries(vcanoid_bus_recording PUBLIC vcanoid_trace)
# Replay onto live buses (trace/replay.h): lockstep, paced, SocketCAN.
add_library(vcanoid_trace_replay STATIC replay.cc)
target_link_libraries(vcanoid_trace_replay PUBLIC vcanoid_trace vcanoid_channel PRIVATE vcanoid_clock vcanoid_common)
# Signal-level decode and diff through a DBC (trace/signals.h).
add_library(vcanoid_trace_signals STATIC signals.cc)
target_link_libraries(vcanoid_trace_signals PUBLIC vcanoid_trace vcanoid_dbc PRIVATE nlohmann_json::nlohmann_json)
# PNG plots of bus load and signals (trace/plot.h). The drawing (OpenCV) is
# a module, lib/vcanoid/vcanoid_trace_plot_png.so, loaded on the first
# write_plot_png() (common/module.h): linking the plots costs no start-up.
add_library(vcanoid_trace_plot STATIC plot.cc)
target_link_libraries(vcanoid_trace_plot PUBLIC vcanoid_trace_signals PRIVATE vcanoid_common)
add_library(vcanoid_trace_plot_png MODULE plot_png.cc)
set_target_properties(vcanoid_trace_plot_png PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib/vcanoid")
target_include_directories(vcanoid_trace_plot_png PRIVATE ${OpenCV_INCLUDE_DIRS})
# Everything it calls is in OpenCV and libstdc++: a reference to vcanoid code
# would not resolve when it is loaded, so it fails the link instead.
target_link_options(vcanoid_trace_plot_png PRIVATE "LINKER:--no-undefined")
target_link_libraries(vcanoid_trace_plot_png PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
add_dependencies(vcanoid_trace_plot vcanoid_trace_plot_png)
# Bus load per window of a trace (trace/load.h), for `trace stats`.
add_library(vcanoid_trace_load STATIC load.cc)
target_link_libraries(vcanoid_trace_load PUBLIC vcanoid_trace vcanoid_bit_timing)
