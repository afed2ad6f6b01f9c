add_subdirectory(clock)

# sim component targets

# The robot description (robot.json + URDF). Links urdfdom, not Simbody: the
# host and the launcher use it too.
add_library(vcanoid_robot robot/robot_description.cc)
target_include_directories(vcanoid_robot PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vcanoid_robot
  PUBLIC urdfdom::urdfdom_model
  PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(vcanoid_robot PRIVATE VCANOID_SOURCE_DIR="${VCANOID_SOURCE_DIR}")
install(DIRECTORY models/ DESTINATION share/vcanoid/models FILES_MATCHING PATTERN "*.urdf" PATTERN "*.json")
