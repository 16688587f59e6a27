# Codec unit tests, plus the fuzz corpus replayed through the fuzz entry function
# (tests/fuzz/codec_fuzz_body.cpp) so it runs with every ctest, without libFuzzer.
coverd_test(test_codec SINGLE_THREADED
  SOURCES codec_test.cpp codec_corpus_test.cpp ${PROJECT_SOURCE_DIR}/tests/fuzz/codec_fuzz_body.cpp
  DEPS coverd_khepera)
target_include_directories(test_codec PRIVATE ${PROJECT_SOURCE_DIR}/tests/fuzz)
