# sim component targets

# URDF -> plain tree with contact points, and the collision mesh readers:
# Simbody-free, so that the launcher checks a robot's ground contact
# without linking the physics.
add_library(vcanoid_urdf urdf_model.cc mesh.cc)
target_link_libraries(vcanoid_urdf PUBLIC vcanoid_robot)

# The simulated body: URDF -> Simbody, contact, fixed-step integration.
add_library(vcanoid_plant plant.cc scene.cc sensors.cc)
target_link_libraries(vcanoid_plant PUBLIC vcanoid_urdf vcanoid_robot PRIVATE vcanoid_common SimTKsimbody SimTKmath SimTKcommon nlohmann_json::nlohmann_json)
# Simbody 3.7's headers do not compile as C++20: ContactGeometry.h's
# TypeId operator== becomes ambiguous with C++20's rewritten comparisons.
# The sources that include Simbody are C++17; their headers stay Simbody-free.
set_target_properties(vcanoid_plant PROPERTIES CXX_STANDARD 17)
# GCC 12 reports -Warray-bounds inside Simbody's inlined Vec/Rotation code
# (a false positive on its strided Vec views; system-header status does not
# cover middle-end warnings). Off for the file that includes Simbody only.
set_source_files_properties(plant.cc PROPERTIES COMPILE_OPTIONS "-Wno-array-bounds")

# Pinhole camera (ray cast into OpenCV images): head camera, snapshots.
add_library(vcanoid_camera camera.cc)
target_include_directories(vcanoid_camera PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vcanoid_camera PUBLIC vcanoid_plant ${OpenCV_LIBS})

# Third-person views with the head camera inset: PNG snapshots, MP4 video.
add_library(vcanoid_video video.cc plot.cc)
target_include_directories(vcanoid_video PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vcanoid_video PUBLIC vcanoid_camera ${OpenCV_LIBS})

# The control socket (server and client) on its own, without Simbody, so the
# host console can push the body without linking the plant.
add_library(vcanoid_sim_control control_socket.cc)
target_link_libraries(vcanoid_sim_control PRIVATE vcanoid_common)

# The vcanoid-sim loop (library, so tests drive it without the CLI) and its CLI.
add_library(vcanoid_fault_specs fault_specs.cc)
add_library(vcanoid_sim_runner sim_runner.cc)
target_link_libraries(vcanoid_sim_runner PRIVATE vcanoid_common PUBLIC vcanoid_fault_specs vcanoid_plant vcanoid_clock vcanoid_sim_control vcanoid_video)
add_executable(vcanoid-sim sim_main.cc)
target_link_libraries(vcanoid-sim PRIVATE vcanoid_sim_runner CLI11::CLI11)
