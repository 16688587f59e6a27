# Build settings shared by every coverd target, carried by one interface target
# instead of directory-wide flags.
add_library(coverd_options INTERFACE)
target_compile_features(coverd_options INTERFACE cxx_std_20)
target_compile_definitions(coverd_options INTERFACE COVERD_VERSION="${PROJECT_VERSION}")
target_compile_options(coverd_options INTERFACE -Wall -Wextra -Werror -Wpedantic -Wshadow
                                                -Wnon-virtual-dtor)

if(COVERD_SANITIZE STREQUAL "address")
  set(_coverd_san -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
elseif(COVERD_SANITIZE STREQUAL "thread")
  set(_coverd_san -fsanitize=thread -fno-omit-frame-pointer)
elseif(NOT COVERD_SANITIZE STREQUAL "")
  message(FATAL_ERROR "COVERD_SANITIZE must be address, thread or empty, not '${COVERD_SANITIZE}'")
endif()
if(_coverd_san)
  # GCC's -Wmismatched-new-delete misfires on Boost.Asio's awaitable frame allocator once the
  # sanitizer builds inline it differently (operator new/delete are a matching class pair).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    list(APPEND _coverd_san_warn -Wno-mismatched-new-delete)
    # GCC 12's -Wtsan: TSan does not model the std::atomic_thread_fence in Boost.Asio's
    # std_fenced_block; Asio's cross-thread hand-offs go through its scheduler's mutex anyway.
    if(COVERD_SANITIZE STREQUAL "thread")
      list(APPEND _coverd_san_warn -Wno-tsan)
    endif()
  endif()
  target_compile_options(coverd_options INTERFACE ${_coverd_san} ${_coverd_san_warn})
  target_link_options(coverd_options INTERFACE ${_coverd_san})
endif()

# coverd_library(NAME SOURCES ... [DEPS ...]): one static library per component.
function(coverd_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE coverd_options)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# coverd_program(NAME SOURCES ... [DEPS ...]): a program landing in build/.
function(coverd_program name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} coverd_options)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  install(TARGETS ${name} RUNTIME DESTINATION bin)
endfunction()
