# Build settings shared by every coverd target, carried by one interface target
# instead of directory-wide flags.
add_library(coverd_options INTERFACE)
target_compile_features(coverd_options INTERFACE cxx_std_20)
target_compile_definitions(coverd_options INTERFACE COVERD_VERSION="${PROJECT_VERSION}")
target_compile_options(coverd_options INTERFACE -Wall -Wextra -Werror -Wpedantic -Wshadow
                                                -Wnon-virtual-dtor)
# Clang 14 implements C++20 coroutines, but Boost 1.74's Asio only looks for them under GCC and
# MSVC (with clang it expects the old <experimental/coroutine>): tell it they are there, so that
# clang (the sanitizer trees, the fuzz targets) builds the same awaitable code as GCC.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  target_compile_definitions(coverd_options INTERFACE BOOST_ASIO_HAS_CO_AWAIT=1
                                                      BOOST_ASIO_HAS_STD_COROUTINE=1)
endif()

if(COVERD_SANITIZE STREQUAL "address")
  set(_coverd_san -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
elseif(COVERD_SANITIZE STREQUAL "thread")
  set(_coverd_san -fsanitize=thread -fno-omit-frame-pointer)
elseif(NOT COVERD_SANITIZE STREQUAL "")
  message(FATAL_ERROR "COVERD_SANITIZE must be address, thread or empty, not '${COVERD_SANITIZE}'")
endif()
# The Sanitize build type: -O1 (what the sanitizers' authors recommend: fast enough to run, and
# stacks that still match the source) and -g1 (line tables for the stack traces, no variable info:
# most of -g's compile time), NDEBUG as in the shipped RelWithDebInfo build.
set(CMAKE_CXX_FLAGS_SANITIZE "-O1 -g1 -DNDEBUG" CACHE STRING "Flags of the Sanitize build type")
set(CMAKE_EXE_LINKER_FLAGS_SANITIZE "" CACHE STRING "Linker flags of the Sanitize build type")
set(CMAKE_SHARED_LINKER_FLAGS_SANITIZE "" CACHE STRING "Linker flags of the Sanitize build type")
mark_as_advanced(CMAKE_CXX_FLAGS_SANITIZE CMAKE_EXE_LINKER_FLAGS_SANITIZE
                 CMAKE_SHARED_LINKER_FLAGS_SANITIZE)

if(_coverd_san)
  # GCC's -Wmismatched-new-delete misfires on Boost.Asio's awaitable frame allocator once the
  # sanitizer builds inline it differently (operator new/delete are a matching class pair).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    list(APPEND _coverd_san_warn -Wno-mismatched-new-delete)
    # ... and -Wmaybe-uninitialized on libstdc++'s std::regex (std::function inside _StateT) at
    # the Sanitize build's -O1 with ASan (tests/daemon/test_systemd_units.cpp): a false alarm in
    # the library's own code, which the normal build keeps checking.
    list(APPEND _coverd_san_warn -Wno-maybe-uninitialized)
    # GCC 12's -Wtsan: TSan does not model the std::atomic_thread_fence in Boost.Asio's
    # std_fenced_block; Asio's cross-thread hand-offs go through its scheduler's mutex anyway.
    if(COVERD_SANITIZE STREQUAL "thread")
      list(APPEND _coverd_san_warn -Wno-tsan)
    endif()
  endif()
  # Clang 14's -fsanitize=function (part of undefined) puts a type check before each function
  # and cannot emit it for the pieces a coroutine is split into ("Cannot represent a difference
  # across sections"); the check (calls through a function pointer of the wrong type) is left
  # out there, the other UBSan checks stay.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND COVERD_SANITIZE STREQUAL "address")
    list(APPEND _coverd_san -fno-sanitize=function)
  endif()
  target_compile_options(coverd_options INTERFACE ${_coverd_san} ${_coverd_san_warn})
  target_link_options(coverd_options INTERFACE ${_coverd_san})
endif()

# coverd_unity(TARGET [ALWAYS]): the target's sources compile as one translation unit (batches of
# 8), so the headers every file shares (Boost.Asio, nlohmann/json, OpenCV, Eigen, GoogleTest) are
# parsed, and their templates instantiated and compiled, once per batch instead of once per file:
# under ASan+UBSan a library builds in a third of the CPU time, with GCC at -O2 -g all of them in
# under 290 s of CPU against 484 s file by file. Libraries and programs do so with COVERD_UNITY (the
# sanitizer trees, and every tree CI builds: .ci/run), so that a developer's build still compiles
# each of their files on its own and catches a missing include; test binaries (ALWAYS) in every
# tree, where they are most of the build. File-local names must differ between the files of one
# target; one whose files clash when merged sets UNITY_BUILD OFF, or SKIP_UNITY_BUILD_INCLUSION on
# the one file, after it is declared.
function(coverd_unity name)
  cmake_parse_arguments(ARG "ALWAYS" "" "" ${ARGN})
  if(COVERD_UNITY OR ARG_ALWAYS)
    set_target_properties(${name} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
    # GCC's -Wsubobject-linkage exempts only the main file's anonymous-namespace types; in a
    # unity file every .cpp is an included one, so it fires on every coroutine frame or class
    # holding a file-local type. Each .cpp still gets the warning when built on its own.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      target_compile_options(${name} PRIVATE
                             $<$<BOOL:$<TARGET_PROPERTY:UNITY_BUILD>>:-Wno-subobject-linkage>)
    endif()
  endif()
endfunction()

# coverd_library(NAME SOURCES ... [DEPS ...]): one static library per component.
function(coverd_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE coverd_options)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  coverd_unity(${name})
endfunction()

# coverd_program(NAME SOURCES ... [DEPS ...]): a program landing in build/.
function(coverd_program name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} coverd_options)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  coverd_unity(${name})
endfunction()
