# The host: CAN master, safety supervisor, console.
find_library(READLINE_LIBRARY readline REQUIRED)
add_subdirectory(language)

add_library(vcanoid_console STATIC console_parser.cc)
target_link_libraries(vcanoid_console PUBLIC vcanoid_fault_specs)  # push bounds

# The ISO-TP firmware updater on its own (its frames pass the safety
# supervisor): `vcanoid flash` links it without readline or the language
# pipeline.
add_library(vcanoid_firmware_update STATIC firmware_update.cc)
target_link_libraries(vcanoid_firmware_update PUBLIC vcanoid_safety vcanoid_firmware_core vcanoid_protocol vcanoid_channel vcanoid_clock)

# Limbs and legs from the URDF (node supervision), and the arms' IK and the
# gravity compensation built on them: `vcanoid eval motion` links these
# without the console.
add_library(vcanoid_node_roles STATIC node_roles.cc)
target_link_libraries(vcanoid_node_roles PUBLIC vcanoid_robot)
add_library(vcanoid_wbc_arm STATIC wbc/arm_ik.cc wbc/gravity.cc)
target_link_libraries(vcanoid_wbc_arm PUBLIC vcanoid_node_roles vcanoid_robot)

# The safety supervisor, its motion shaping and the operator's passphrase
# (libsodium) on their own: `vcanoid flash` and `vcanoid eval safety` link
# them without the rest of the host.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
add_library(vcanoid_safety STATIC motion_shaping.cc safety_supervisor.cc operator_auth.cc)
target_link_libraries(vcanoid_safety PUBLIC vcanoid_console vcanoid_node_roles vcanoid_robot vcanoid_protocol vcanoid_e2e vcanoid_firmware_core
  PkgConfig::SODIUM)

# Whole-body control (docs/control.md): the balance estimator and
# controller, the support polygon, walking. The feet's collision geometry
# comes from the simulator's URDF reader (vcanoid_urdf, Simbody-free).
add_library(vcanoid_wbc STATIC wbc/balance.cc wbc/support_polygon.cc wbc/walk.cc wbc/fall_detector.cc)
target_link_libraries(vcanoid_wbc PUBLIC vcanoid_robot PRIVATE vcanoid_urdf)

# The console runs plans (skills), hears WAV files (voice) and pushes the sim
# (its control socket).
add_library(vcanoid_host STATIC sensor_nodes.cc can_master.cc host_app.cc)
target_link_libraries(vcanoid_host PUBLIC vcanoid_safety vcanoid_wbc vcanoid_wbc_arm vcanoid_node_roles vcanoid_console vcanoid_firmware_update vcanoid_firmware_core vcanoid_robot vcanoid_protocol vcanoid_e2e
  vcanoid_channel vcanoid_candump_log vcanoid_bus_recording vcanoid_clock vcanoid_skills vcanoid_voice vcanoid_sim_control ${READLINE_LIBRARY})

add_executable(vcanoid-host host_main.cc)
target_link_libraries(vcanoid-host PRIVATE vcanoid_host CLI11::CLI11)
