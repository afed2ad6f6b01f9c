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

find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Simbody REQUIRED)
find_package(urdfdom REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)

enable_testing()
set(VCANOID_SOURCE_DIR "${CMAKE_SOURCE_DIR}")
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
add_subdirectory(tests)

# `cmake --install`: every executable into bin/ (the launcher finds its
# siblings beside itself), the shipped data into share/vcanoid/.
install(TARGETS vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-host vcanoid-dbcgen RUNTIME DESTINATION bin)
