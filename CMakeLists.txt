cmake_minimum_required(VERSION 3.25)
project(vcanoid VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Release keeps assertions on (no -DNDEBUG): Debian's Simbody is built without
# NDEBUG, and its headers change inline behaviour under NDEBUG (see docs/sim.md).
set(CMAKE_CXX_FLAGS_RELEASE "-O2")

option(VCANOID_WERROR "Treat warnings as errors" OFF)
# A clang build of the libFuzzer targets only (tools/test makes it in
# build-fuzz): every library is instrumented so that fuzzing is coverage-guided.
option(VCANOID_FUZZ "Build libFuzzer targets (clang)" OFF)
if(VCANOID_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -g)
  add_link_options(-fsanitize=address,undefined)
endif()
add_compile_options(-Wall -Wextra -Wpedantic)
if(VCANOID_WERROR)
  add_compile_options(-Werror)
endif()

# A binary loads only the shared libraries it calls into: a command that
# links a static library for one function does not start its other users'
# dependencies (the vcanoid-* tools, tools/cli/CMakeLists.txt).
add_link_options("LINKER:--as-needed")

find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Simbody REQUIRED)
find_package(urdfdom REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(yaml-cpp REQUIRED)  # HIL scenario files (tools/hil/scenario.h)

# Optional parts, each ON by default when its package is installed. A command
# that needs a part left out says "built without X (configure with
# -DVCANOID_WITH_X=ON, needs package Y)" and exits 1 (common/built_without.h).

# vcanoid_part(NAME "description" FOUND...): the option VCANOID_WITH_NAME,
# ON by default when every FOUND variable (find_library/find_path results)
# is set; turned ON without them, it stops the configure step.
function(vcanoid_part name description)
  set(found ON)
  foreach(v IN LISTS ARGN)
    if(NOT ${v})
      set(found OFF)
    endif()
  endforeach()
  option(VCANOID_WITH_${name} "${description}" ${found})
  if(VCANOID_WITH_${name} AND NOT found)
    message(FATAL_ERROR "VCANOID_WITH_${name}=ON, but ${description} is not found; install it, "
                        "or configure with -DVCANOID_WITH_${name}=OFF to build without it")
  endif()
endfunction()

find_library(VCANOID_MUJOCO_LIBRARY mujoco)
find_path(VCANOID_MUJOCO_INCLUDE mujoco/mujoco.h)
vcanoid_part(MUJOCO "vcanoid bench sim's comparison with MuJoCo (libmujoco-dev)"
  VCANOID_MUJOCO_LIBRARY VCANOID_MUJOCO_INCLUDE)

find_library(VCANOID_POCKETSPHINX_LIBRARY pocketsphinx)
find_library(VCANOID_SPHINXBASE_LIBRARY sphinxbase)
find_library(VCANOID_ESPEAK_NG_LIBRARY espeak-ng)
# (Debian's sphinxbase.pc names an include folder that does not exist, so no pkg-config.)
find_path(VCANOID_POCKETSPHINX_INCLUDE pocketsphinx.h PATH_SUFFIXES pocketsphinx)
find_path(VCANOID_SPHINXBASE_INCLUDE cmd_ln.h PATH_SUFFIXES sphinxbase x86_64-linux-gnu/sphinxbase)
vcanoid_part(VOICE "voice in and out, pocketsphinx and espeak-ng (libpocketsphinx-dev, libespeak-ng-dev)"
  VCANOID_POCKETSPHINX_LIBRARY VCANOID_SPHINXBASE_LIBRARY VCANOID_ESPEAK_NG_LIBRARY
  VCANOID_POCKETSPHINX_INCLUDE VCANOID_SPHINXBASE_INCLUDE)

find_library(VCANOID_HTTPLIB_LIBRARY cpp-httplib)
find_path(VCANOID_HTTPLIB_INCLUDE httplib.h)
vcanoid_part(LLM "the LLM interpreter's HTTP client, cpp-httplib (libcpp-httplib-dev)"
  VCANOID_HTTPLIB_LIBRARY VCANOID_HTTPLIB_INCLUDE)

# Tests (tests/) as include(CTest) has them: BUILD_TESTING, default ON.
option(BUILD_TESTING "Build the tests" ON)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
message(STATUS "vcanoid: MuJoCo ${VCANOID_WITH_MUJOCO}, voice ${VCANOID_WITH_VOICE}, LLM ${VCANOID_WITH_LLM}, "
               "tests ${BUILD_TESTING}")

set(VCANOID_SOURCE_DIR "${CMAKE_SOURCE_DIR}")
# One include root: every #include "folder/file.h" is a path from the
# project root; generated sources keep the same paths under build/generated
# (dbc/vcanoid_protocol.h, tools/cli/command_table.h), included by the
# targets that own them.
include_directories("${PROJECT_SOURCE_DIR}")
set(VCANOID_GENERATED_DIR "${CMAKE_BINARY_DIR}/generated")
# Third-party test data (humanoid URDFs, real-world DBC files) never lives in
# this repository. One setting says where it is: VCANOID_TESTDATA_DIR, from
# the environment or the CMake cache, by default ../shared/testdata when that
# exists. Without it the tests labelled `external` are not run (tools/test
# says which). docs/testing.md.
if(DEFINED ENV{VCANOID_TESTDATA_DIR})
  set(_vcanoid_testdata_default "$ENV{VCANOID_TESTDATA_DIR}")
elseif(EXISTS "${CMAKE_SOURCE_DIR}/../shared/testdata")
  get_filename_component(_vcanoid_testdata_default "${CMAKE_SOURCE_DIR}/../shared/testdata" ABSOLUTE)
else()
  set(_vcanoid_testdata_default "")
endif()
set(VCANOID_TESTDATA_DIR "${_vcanoid_testdata_default}" CACHE PATH "third-party test data (robots/, dbc/); empty: external tests are not run")

# Shipped data (common/resource.h): share/vcanoid/ under the install prefix,
# and the same layout in the build tree as links into the source folders, so
# a binary finds its data from where it is and no source path is compiled in.
function(vcanoid_data source dest)
  set(link "${CMAKE_BINARY_DIR}/share/vcanoid/${dest}")
  get_filename_component(parent "${link}" DIRECTORY)
  file(MAKE_DIRECTORY "${parent}")
  file(CREATE_LINK "${CMAKE_SOURCE_DIR}/${source}" "${link}" SYMBOLIC)
  get_filename_component(dest_dir "share/vcanoid/${dest}" DIRECTORY)
  if(IS_DIRECTORY "${CMAKE_SOURCE_DIR}/${source}")
    install(DIRECTORY "${source}/" DESTINATION "share/vcanoid/${dest}")
  else()
    install(FILES "${source}" DESTINATION "${dest_dir}")
  endif()
endfunction()
vcanoid_data(sim/models models)
vcanoid_data(dbc/vcanoid.dbc dbc/vcanoid.dbc)
vcanoid_data(host/language/data language)

# Output every executable into one folder so the launcher finds its siblings.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

add_subdirectory(common)
add_subdirectory(clock)
add_subdirectory(bus)
add_subdirectory(robot)
add_subdirectory(dbc)
add_subdirectory(firmware)
add_subdirectory(trace)
add_subdirectory(sim)
add_subdirectory(host)
add_subdirectory(tools)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()

# `cmake --install`: every executable into bin/ (the launcher and the
# vcanoid front find their siblings beside themselves), loadable modules into
# lib/vcanoid/ (found from bin/ as ../lib/vcanoid), the shipped data into
# share/vcanoid/.
install(TARGETS vcanoid ${VCANOID_CLI_TOOLS} vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host vcanoid-dbcgen
  RUNTIME DESTINATION bin)
install(TARGETS vcanoid_trace_plot_png LIBRARY DESTINATION lib/vcanoid)
