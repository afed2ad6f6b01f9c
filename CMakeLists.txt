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
set(VCANOID_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "shared/ folder with testdata")
set(VCANOID_SOURCE_DIR "${CMAKE_SOURCE_DIR}")

# Output every executable into one folder so the launcher finds its siblings.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

add_subdirectory(bus)
add_subdirectory(dbc)
add_subdirectory(firmware)
add_subdirectory(sim)
add_subdirectory(host)
add_subdirectory(tools)
add_subdirectory(tests)
