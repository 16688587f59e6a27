#pragma once
// The codec fuzz entry point, shared by the libFuzzer target (fuzz_codec_main.cpp) and the
// corpus regression test (tests/codec/codec_corpus_test.cpp). It checks invariants and aborts
// the process on a violation; it returns 0 otherwise.

#include <cstddef>
#include <cstdint>

int coverd_fuzz_codec(const std::uint8_t* data, std::size_t size);
