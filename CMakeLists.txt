cmake_minimum_required(VERSION 3.25)
project(coverd VERSION 0.1.0 DESCRIPTION "Coverage robot daemon and metrics" LANGUAGES CXX)

set(COVERD_SANITIZE "" CACHE STRING "Sanitizer build: address (ASan+UBSan), thread (TSan), or empty")
set_property(CACHE COVERD_SANITIZE PROPERTY STRINGS "" address thread)
option(COVERD_TESTS "Build the tests" ON)
option(COVERD_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

option(COVERD_UNITY "Unity (jumbo) builds of our targets: faster from-scratch builds (CI)" OFF)

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Sanitizer builds default to the Sanitize build type (-O1 -g1, cmake/coverd.cmake): they are
# built to run the tests once, so they trade the optimiser and full debug info for build time.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  if(COVERD_SANITIZE)
    set(CMAKE_BUILD_TYPE Sanitize CACHE STRING "Build type" FORCE)
  else()
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
  endif()
endif()

find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)

include(GNUInstallDirs)
include(cmake/coverd.cmake)

add_subdirectory(config)
add_subdirectory(khepera)
add_subdirectory(emulator)
add_subdirectory(planner)
add_subdirectory(metrics)
add_subdirectory(camera)
add_subdirectory(daemon)
add_subdirectory(systemd)

install(DIRECTORY worlds/ DESTINATION ${CMAKE_INSTALL_DATADIR}/coverd/worlds FILES_MATCHING PATTERN "*.json")
install(FILES docs/khepera-protocol.md README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

if(COVERD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
