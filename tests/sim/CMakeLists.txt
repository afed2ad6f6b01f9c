vcanoid_add_test(robot_description_test
  SOURCES robot_description_test.cc
  LIBS vcanoid_robot
  LABELS unit)
