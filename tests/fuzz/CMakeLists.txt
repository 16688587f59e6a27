# libFuzzer targets; included from tests/CMakeLists.txt when COVERD_FUZZ is ON. See README.md.
#
# The sources under test are compiled straight into each fuzz binary (not linked from their
# libraries) so that they get the fuzzer's coverage instrumentation and the sanitizers; none of
# them needs more than header-only dependencies.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "COVERD_FUZZ: the fuzz targets need clang (-DCMAKE_CXX_COMPILER=clang++-14); "
                  "skipped. The corpora still run through test_codec, test_config and "
                  "test_jsonrpc_corpus.")
  return()
endif()

set(_coverd_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
                       -fno-omit-frame-pointer)

add_executable(fuzz_codec fuzz_codec_main.cpp codec_fuzz_body.cpp
                          ${PROJECT_SOURCE_DIR}/khepera/codec.cpp)
target_include_directories(fuzz_codec PRIVATE ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(fuzz_codec PRIVATE ${_coverd_fuzz_flags})
target_link_options(fuzz_codec PRIVATE ${_coverd_fuzz_flags})
target_link_libraries(fuzz_codec PRIVATE coverd_options)
set_target_properties(fuzz_codec PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# Replays the committed corpus under the sanitizers (-runs=0: run the inputs, no mutation).
add_test(NAME fuzz_codec_corpus
         COMMAND fuzz_codec -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

# coverd_fuzz_target(NAME ENTRY DICT SOURCES ... DEPS ...): a libFuzzer binary running the body
# ENTRY (fuzz_bodies.hpp), and a ctest entry replaying tests/fuzz/corpus-NAME under the
# sanitizers.
function(coverd_fuzz_target name entry)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(fuzz_${name} fuzz_main.cpp ${ARG_SOURCES})
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(fuzz_${name} PRIVATE COVERD_FUZZ_ENTRY=${entry})
  target_compile_options(fuzz_${name} PRIVATE ${_coverd_fuzz_flags})
  target_link_options(fuzz_${name} PRIVATE ${_coverd_fuzz_flags})
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_DEPS} coverd_options)
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  add_test(NAME fuzz_${name}_corpus
           COMMAND fuzz_${name} -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus-${name})
endfunction()

coverd_fuzz_target(jsonrpc coverd_fuzz_jsonrpc
  SOURCES jsonrpc_fuzz_body.cpp ${PROJECT_SOURCE_DIR}/daemon/service/json_rpc.cpp
  DEPS nlohmann_json::nlohmann_json)

set(_coverd_config_sources ${PROJECT_SOURCE_DIR}/config/config.cpp
                           ${PROJECT_SOURCE_DIR}/config/world.cpp
                           ${PROJECT_SOURCE_DIR}/config/json_reader.cpp)
coverd_fuzz_target(config coverd_fuzz_config
  SOURCES config_fuzz_body.cpp ${_coverd_config_sources}
  DEPS nlohmann_json::nlohmann_json Eigen3::Eigen)
coverd_fuzz_target(world coverd_fuzz_world
  SOURCES world_fuzz_body.cpp ${_coverd_config_sources}
  DEPS nlohmann_json::nlohmann_json Eigen3::Eigen)
