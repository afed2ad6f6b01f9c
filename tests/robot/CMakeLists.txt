vcanoid_add_test(robot_description_test EXTERNAL
  SOURCES robot_description_test.cc
  LIBS vcanoid_robot
  LABELS unit)
