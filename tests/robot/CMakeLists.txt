vcanoid_add_test(robot_description_test EXTERNAL
  SOURCES robot_description_test.cc
  LIBS vcanoid_robot
  LABELS unit)
vcanoid_add_test(kinematics_test
  SOURCES kinematics_test.cc
  LIBS vcanoid_robot
  LABELS unit)
