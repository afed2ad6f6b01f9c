vcanoid_add_test(urdf_model_test
  SOURCES urdf_model_test.cc
  LIBS vcanoid_plant
  LABELS unit)

vcanoid_add_test(mesh_test
  SOURCES mesh_test.cc
  LIBS vcanoid_urdf
  LABELS unit)

# The mesh-only robot it writes, through the library and the built CLI.
vcanoid_add_test(mesh_robot_test
  SOURCES mesh_robot_test.cc
  LIBS vcanoid_plant nlohmann_json::nlohmann_json
  LABELS integration)
add_dependencies(mesh_robot_test vcanoid-sim-cmd vcanoid-up)

vcanoid_add_test(plant_test EXTERNAL
  SOURCES plant_test.cc
  LIBS vcanoid_plant
  LABELS integration)

vcanoid_add_test(sim_runner_test
  SOURCES sim_runner_test.cc
  LIBS vcanoid_sim_runner Threads::Threads
  LABELS integration)

vcanoid_add_test(sim_hil_test EXTERNAL SOURCES sim_hil_test.cc LIBS vcanoid_hil_support LABELS hil)
add_dependencies(sim_hil_test vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host)
set_tests_properties(sim_hil_test PROPERTIES TIMEOUT 900)

vcanoid_add_fuzzer(urdf_loader_fuzz SOURCES urdf_loader_fuzz.cc LIBS vcanoid_plant)
vcanoid_add_fuzzer(mesh_fuzz SOURCES mesh_fuzz.cc LIBS vcanoid_urdf)

vcanoid_add_test(camera_test SOURCES camera_test.cc LIBS vcanoid_camera LABELS integration)

vcanoid_add_test(video_test SOURCES video_test.cc LIBS vcanoid_sim_runner LABELS integration)
