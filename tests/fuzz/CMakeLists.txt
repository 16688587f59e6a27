# libFuzzer targets; included from tests/CMakeLists.txt when COVERD_FUZZ is ON. See README.md.
#
# codec.cpp is compiled straight into the fuzz binary (not linked from coverd_khepera) so that it
# gets the fuzzer's coverage instrumentation and the sanitizers; the codec has no other deps.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "COVERD_FUZZ: fuzz_codec needs clang (-DCMAKE_CXX_COMPILER=clang++-14); skipped. "
                  "The corpus still runs through test_codec.")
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
