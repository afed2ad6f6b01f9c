# The robot description (robot.json + URDF). Links urdfdom, not Simbody: the
# host and the launcher use it too.
# TinyXML (urdfdom's own XML parser; liburdfdom-dev depends on
# libtinyxml-dev): to define an undefined "world" parent before urdfdom reads
# the file.
find_library(VCANOID_TINYXML_LIBRARY tinyxml)
if(NOT VCANOID_TINYXML_LIBRARY)
  message(FATAL_ERROR "libtinyxml not found (Debian: libtinyxml-dev, a dependency of liburdfdom-dev)")
endif()
add_library(vcanoid_robot robot_description.cc kinematics.cc)
target_link_libraries(vcanoid_robot
  PUBLIC urdfdom::urdfdom_model Eigen3::Eigen
  PRIVATE vcanoid_common nlohmann_json::nlohmann_json ${VCANOID_TINYXML_LIBRARY})

