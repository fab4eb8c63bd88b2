cmake_minimum_required(VERSION 3.25)
project(cuetrack VERSION 0.1.0 LANGUAGES CXX)

# Build policy: C++20, warnings on, ccache when present, binaries in build/bin.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(CUETRACK_BUILD_TESTS "Build the test suite" ON)
option(CUETRACK_BUILD_BENCH "Build the benchmarks" ON)
# OFF: only what the tests run (no tuning aids, no browser-test server).
option(CUETRACK_BUILD_TOOLS "Build tools the C++ tests do not need" ON)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio video dnn objdetect)
find_package(TBB REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
include(${CMAKE_SOURCE_DIR}/cmake/Sanitizers.cmake)  # CUETRACK_SANITIZE
include(${CMAKE_SOURCE_DIR}/cmake/Fuzz.cmake)        # CUETRACK_FUZZ

# Where the shared (read-only, research-licence) data lives; tests skip without it.
set(CUETRACK_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "Path to the shared data folder")
set(CUETRACK_VTEST "/usr/share/doc/opencv-doc/examples/data/vtest.avi" CACHE FILEPATH "Default recorded feed")

include_directories(${CMAKE_SOURCE_DIR})
list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)

add_subdirectory(core)
add_subdirectory(config)
add_subdirectory(pipeline)
add_subdirectory(eval)
add_subdirectory(net)
add_subdirectory(daemon)
add_subdirectory(systemd)
if(CUETRACK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CUETRACK_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(CUETRACK_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
