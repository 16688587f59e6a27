find_package(GTest REQUIRED)
include(GoogleTest)

# coverd_test(NAME [SINGLE_THREADED] SOURCES ... DEPS ...): one GoogleTest binary; every case its
# own CTest test. Its files compile as one unity batch (cmake/coverd.cmake), so their file-local
# names must differ. SINGLE_THREADED: neither the binary nor any program it starts runs code of
# ours on a second thread, so TSan has nothing to check there: a TSan tree leaves it unbuilt.
function(coverd_test name)
  cmake_parse_arguments(ARG "SINGLE_THREADED" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main GTest::gmock
                                        coverd_options)
  target_compile_definitions(${name} PRIVATE COVERD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             COVERD_BINARY_DIR="${PROJECT_BINARY_DIR}")
  coverd_unity(${name} ALWAYS)
  if(ARG_SINGLE_THREADED AND COVERD_SANITIZE STREQUAL "thread")
    set_target_properties(${name} PROPERTIES EXCLUDE_FROM_ALL ON)
    return()
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300)
endfunction()

add_subdirectory(config)
add_subdirectory(codec)
add_subdirectory(emulator)
add_subdirectory(driver)
add_subdirectory(programs)
add_subdirectory(planner)
add_subdirectory(metrics)
add_subdirectory(camera)
add_subdirectory(daemon)

if(COVERD_FUZZ)
  add_subdirectory(fuzz)
endif()
