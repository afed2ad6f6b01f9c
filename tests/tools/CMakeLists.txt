# The benchmark commands themselves: each runs (small) and prints the JSON
# keys its issue names. Figures are not judged here.
add_test(NAME bench_smoke_test COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/bench_smoke_test.sh $<TARGET_FILE:vcanoid>)
set_tests_properties(bench_smoke_test PROPERTIES LABELS integration TIMEOUT 600)

# The vcanoid front over its vcanoid-* tools (tools/cli/registry.h).
add_test(NAME cli_front_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_front_test.sh
  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${VCANOID_GENERATED_DIR}/tools/cli/command_table.h)
set_tests_properties(cli_front_test PROPERTIES LABELS integration TIMEOUT 120)

# Operators (docs/safety.md): enrolment, and the host's login at start.
add_test(NAME operator_cmd_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/operator_cmd_test.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(operator_cmd_test PROPERTIES LABELS integration TIMEOUT 300)

# cmake --install gives a tree that works with the source folder out of sight.
add_test(NAME install_test COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR} ${VCANOID_SOURCE_DIR})
set_tests_properties(install_test PROPERTIES LABELS integration TIMEOUT 600)

# HIL scenario files and the step engine, in-process (docs/hil.md).
vcanoid_add_test(hil_test SOURCES hil_test.cc LIBS vcanoid_hil LABELS unit)
vcanoid_add_fuzzer(hil_scenario_fuzz SOURCES hil_scenario_fuzz.cc LIBS vcanoid_hil_scenario)

# vcanoid hil run on the whole robot: every step kind passes and fails,
# JUnit read by junitparser, determinism, malformed files, a firmware with a
# longer watchdog (needs the robot's processes built: ninja vcanoid).
add_test(NAME hil_run_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hil_run_test.py
  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${VCANOID_SOURCE_DIR})
set_tests_properties(hil_run_test PROPERTIES LABELS hil TIMEOUT 900)

# The example library (examples/hil/): every scenario passes on the embedded
# bus, and the ones without bus faults on vcan in user-mode Linux.
file(GLOB vcanoid_hil_examples CONFIGURE_DEPENDS ${VCANOID_SOURCE_DIR}/examples/hil/*.yaml)
add_test(NAME hil_examples COMMAND $<TARGET_FILE:vcanoid> hil run ${vcanoid_hil_examples}
  --out ${CMAKE_CURRENT_BINARY_DIR}/hil_examples --junit ${CMAKE_CURRENT_BINARY_DIR}/hil_examples.xml)
set_tests_properties(hil_examples PROPERTIES LABELS hil TIMEOUT 600)
include(${VCANOID_SOURCE_DIR}/tests/vcan/vcan_test.cmake)
vcanoid_add_vcan_test(hil_examples_on_vcan
  COMMAND vcanoid hil run --bus vcan --out ${CMAKE_CURRENT_BINARY_DIR}/hil_examples_on_vcan
    ${VCANOID_SOURCE_DIR}/examples/hil/host_loss.yaml ${VCANOID_SOURCE_DIR}/examples/hil/estop.yaml
    ${VCANOID_SOURCE_DIR}/examples/hil/joint_loss.yaml
  IFACES vcan0,vcan1,vcan2,vcan3
  MEM 2G
  TIMEOUT 1200)

# The Python ways in (examples/python, docs/hil.md "From Python"): python-can
# through vcanoid bus socketcand, and a scenario file from pytest.
add_test(NAME hil_python_test COMMAND ${CMAKE_COMMAND} -E env VCANOID_BIN=${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
  /usr/bin/python3 -m pytest -q -p no:cacheprovider ${VCANOID_SOURCE_DIR}/examples/python
  --junitxml=${CMAKE_CURRENT_BINARY_DIR}/hil_python_test.xml)
set_tests_properties(hil_python_test PROPERTIES LABELS hil TIMEOUT 600)

# Campaigns on a real single-node Slurm cluster (munged, slurmctld, slurmd as
# root, configuration in a scratch folder): 4 shards, merged, equal to the
# local run (docs/hil.md "On Slurm"). Skipped without root or slurm-wlm.
add_test(NAME hil_slurm_test COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/hil_slurm_test.sh
  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${VCANOID_SOURCE_DIR})
set_tests_properties(hil_slurm_test PROPERTIES LABELS hil TIMEOUT 600 SKIP_RETURN_CODE 77)

# The stop judgement and the recording / state-log readers (tools/safety_judge.h).
vcanoid_add_test(safety_judge_test SOURCES safety_judge_test.cc LIBS vcanoid_safety_judge LABELS unit)
