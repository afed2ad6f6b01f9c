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

vcanoid_add_test(sim_runner_test
  SOURCES sim_runner_test.cc
  LIBS vcanoid_sim_runner Threads::Threads
  LABELS integration)
