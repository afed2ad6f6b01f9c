vcanoid_add_test(robot_description_test
  SOURCES robot_description_test.cc
  LIBS vcanoid_robot
  LABELS unit)

vcanoid_add_test(urdf_model_test
  SOURCES urdf_model_test.cc
  LIBS vcanoid_plant
  LABELS unit)

vcanoid_add_test(plant_test
  SOURCES plant_test.cc
  LIBS vcanoid_plant
  LABELS integration)
