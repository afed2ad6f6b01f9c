# The vcanoid command, git style (registry.h): a small front, `vcanoid`,
# lists the commands and execs `vcanoid-NAME` (`vcanoid-bench-NAME`,
# `vcanoid-eval-NAME`) from its own folder; each tool is one *_cmd.cc with
# the shared tool_main.cc, and links only what that command uses, so that
# `vcanoid trace stats` or `vcanoid dbc check` in a shell loop start like
# can-utils rather than loading MuJoCo, OpenCV and pocketsphinx.

# The command table: generated at build time from each *_cmd.cc's
# registration line, the one declaration of its name and summary.
file(GLOB vcanoid_cli_sources CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*_cmd.cc)
list(REMOVE_ITEM vcanoid_cli_sources groups_cmd.cc)
include(${CMAKE_CURRENT_SOURCE_DIR}/command_table.cmake)
# The robot's processes, whose names the command tools must not take.
set(vcanoid_cli_taken vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-sensor vcanoid-host vcanoid-dbcgen)
string(REPLACE ";" "|" vcanoid_cli_taken_arg "${vcanoid_cli_taken}")
set(vcanoid_cli_table "${VCANOID_GENERATED_DIR}/tools/cli/command_table.h")
add_custom_command(
  OUTPUT "${vcanoid_cli_table}"
  COMMAND ${CMAKE_COMMAND} -DDIR=${CMAKE_CURRENT_SOURCE_DIR} -DOUT=${vcanoid_cli_table}
          -DTAKEN=${vcanoid_cli_taken_arg}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/command_table.cmake
  DEPENDS ${vcanoid_cli_sources} command_table.cmake
  COMMENT "Generating tools/cli/command_table.h from tools/cli/*_cmd.cc"
  VERBATIM)

add_library(vcanoid_cli_registry STATIC registry.cc)

# The front: no command's libraries, only the table and exec.
add_executable(vcanoid main.cc dispatch.cc groups_cmd.cc "${vcanoid_cli_table}")
target_include_directories(vcanoid PRIVATE "${VCANOID_GENERATED_DIR}")
target_link_libraries(vcanoid PRIVATE vcanoid_cli_registry vcanoid_common)

# What each command links besides the registry, CLI11 and nlohmann-json:
# vcanoid_cli_libs_<file stem>. A *_cmd.cc without an entry stops the
# configure step, so a new command says what it needs.
set(vcanoid_cli_libs_bench_bus vcanoid_bus_bench)
set(vcanoid_cli_libs_bench_cli vcanoid_startup_bench vcanoid_common)
set(vcanoid_cli_libs_bench_dbc vcanoid_dbc_load vcanoid_dbc_bench)
set(vcanoid_cli_libs_bench_firmware vcanoid_tools vcanoid_firmware_core vcanoid_clock)
set(vcanoid_cli_libs_bench_hil vcanoid_hil)
set(vcanoid_cli_libs_bench_robot vcanoid_tools vcanoid_robot)
set(vcanoid_cli_libs_bench_sim vcanoid_plant vcanoid_robot ${VCANOID_MUJOCO_LIBRARY})
set(vcanoid_cli_libs_bench_trace vcanoid_channel vcanoid_bus_daemon vcanoid_trace_replay vcanoid_trace vcanoid_clock
  vcanoid_common)
set(vcanoid_cli_libs_bus vcanoid_bus_bridge vcanoid_bus_control vcanoid_socketcand_server vcanoid_embedded_protocol)
set(vcanoid_cli_libs_dbc vcanoid_dbc_load vcanoid_dbc vcanoid_robot)
set(vcanoid_cli_libs_eval_language vcanoid_language)
set(vcanoid_cli_libs_eval_motion vcanoid_tools vcanoid_robot vcanoid_wbc_arm)
set(vcanoid_cli_libs_eval_safety vcanoid_tools vcanoid_safety vcanoid_candump_log vcanoid_safety_judge)
set(vcanoid_cli_libs_eval_voice vcanoid_voice)
set(vcanoid_cli_libs_flash vcanoid_firmware_update vcanoid_safety vcanoid_candump_log vcanoid_robot)
set(vcanoid_cli_libs_hil vcanoid_hil)
set(vcanoid_cli_libs_operator vcanoid_safety)
set(vcanoid_cli_libs_plan vcanoid_language vcanoid_language_llm)
set(vcanoid_cli_libs_say vcanoid_language vcanoid_voice)
set(vcanoid_cli_libs_sim vcanoid_sim_runner vcanoid_video vcanoid_trace_plot vcanoid_trace_signals vcanoid_dbc_load
  vcanoid_sim_control vcanoid_robot)
set(vcanoid_cli_libs_trace vcanoid_tools vcanoid_bit_timing vcanoid_channel vcanoid_trace_plot vcanoid_trace_replay
  vcanoid_trace_signals vcanoid_dbc vcanoid_trace vcanoid_trace_load)
set(vcanoid_cli_libs_up vcanoid_tools vcanoid_channel vcanoid_robot)
set(vcanoid_cli_libs_vcan vcanoid_vcan)
# A command that needs a part switched off (top-level VCANOID_WITH_*) is
# built as a tool that says so and exits 1 (unavailable_main.cc):
# vcanoid_cli_needs_<stem> is "OPTION;what is missing;Debian package".
set(vcanoid_cli_needs_bench_sim "VCANOID_WITH_MUJOCO;MuJoCo;libmujoco-dev")

add_library(vcanoid_cli_tool_main OBJECT tool_main.cc)

set(VCANOID_CLI_TOOLS "")
foreach(source IN LISTS vcanoid_cli_sources)
  string(REGEX REPLACE "_cmd\\.cc$" "" stem "${source}")
  vcanoid_cli_tool_name("${stem}" "${vcanoid_cli_taken}" tool)
  if(NOT DEFINED vcanoid_cli_libs_${stem})
    message(FATAL_ERROR "tools/cli/${source}: no vcanoid_cli_libs_${stem} in tools/cli/CMakeLists.txt (the libraries it links)")
  endif()
  set(needs "${vcanoid_cli_needs_${stem}}")
  set(option "")
  if(needs)
    list(GET needs 0 option)
  endif()
  if(option AND NOT ${option})
    list(GET needs 1 what)
    list(GET needs 2 package)
    string(REPLACE "_" " " words "${stem}")
    add_executable(${tool} unavailable_main.cc)
    target_compile_definitions(${tool} PRIVATE VCANOID_CLI_WORDS="${words}" VCANOID_CLI_WHAT="${what}"
      VCANOID_CLI_OPTION="${option}" VCANOID_CLI_PACKAGE="${package}")
    target_link_libraries(${tool} PRIVATE vcanoid_common)
  else()
    add_executable(${tool} ${source})
    target_link_libraries(${tool} PRIVATE vcanoid_cli_tool_main vcanoid_cli_registry ${vcanoid_cli_libs_${stem}}
      CLI11::CLI11 nlohmann_json::nlohmann_json)
  endif()
  list(APPEND VCANOID_CLI_TOOLS ${tool})
endforeach()
# Building `vcanoid` builds every command (tests depend on `vcanoid` alone).
add_dependencies(vcanoid ${VCANOID_CLI_TOOLS})
set(VCANOID_CLI_TOOLS "${VCANOID_CLI_TOOLS}" PARENT_SCOPE)
