#pragma once
// Fuzz entry points for the JSON-RPC request parser and the config and world loaders, shared
// by the libFuzzer targets (fuzz_main.cpp) and the GoogleTest corpus replays
// (tests/daemon/test_jsonrpc_corpus.cpp, tests/config/test_input_corpus.cpp). Each checks
// invariants and aborts the process on a violation; each returns 0 otherwise.

#include <cstddef>
#include <cstdint>

int coverd_fuzz_jsonrpc(const std::uint8_t* data, std::size_t size);
int coverd_fuzz_config(const std::uint8_t* data, std::size_t size);
int coverd_fuzz_world(const std::uint8_t* data, std::size_t size);
