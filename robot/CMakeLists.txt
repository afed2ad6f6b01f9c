# The robot description (robot.json + URDF). Links urdfdom, not Simbody: the
# host and the launcher use it too.
add_library(vcanoid_robot robot_description.cc)
target_link_libraries(vcanoid_robot
  PUBLIC urdfdom::urdfdom_model
  PRIVATE vcanoid_common nlohmann_json::nlohmann_json)

