find_package(GTest REQUIRED)
include(GoogleTest)

# coverd_test(NAME [SINGLE_THREADED] [UNSANITIZED] SOURCES ... DEPS ...): one GoogleTest binary;
# every case its own CTest test. Its files compile as one unity batch (cmake/coverd.cmake), so
# their file-local names must differ. SINGLE_THREADED: neither the binary nor any program it
# starts runs code of ours on a second thread, so TSan has nothing to check there: a TSan tree
# leaves it unbuilt. UNSANITIZED: its cases are all left out of the sanitizer runs (./dev names
# them and why), so no sanitizer tree builds it.
function(coverd_test name)
  cmake_parse_arguments(ARG "SINGLE_THREADED;UNSANITIZED" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main GTest::gmock
                                        coverd_options)
  target_compile_definitions(${name} PRIVATE COVERD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             COVERD_BINARY_DIR="${PROJECT_BINARY_DIR}")
  coverd_unity(${name} ALWAYS)
  # The test code itself is built for compile time (CI's 25 minutes), while what it tests, the
  # libraries and programs, keeps its tree's flags (-O2 -g shipped, -O1 -g1 sanitized). Measured
  # on the largest test batch: GCC -Og -g0 takes 19 s of CPU against 28 s at -O2 -g; clang with
  # ASan+UBSan at -O0 -g1 14 s against 38 s at -O1 (the code under test is instrumented alike).
  if(COVERD_SANITIZE)
    target_compile_options(${name} PRIVATE -O0)
  elseif(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${name} PRIVATE -Og -g0)
  endif()
  if((ARG_SINGLE_THREADED AND COVERD_SANITIZE STREQUAL "thread") OR
     (ARG_UNSANITIZED AND COVERD_SANITIZE))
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
