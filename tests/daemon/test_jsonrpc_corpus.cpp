// The JSON-RPC fuzz corpus (tests/fuzz/corpus-jsonrpc) replayed through the fuzz body with
// every ctest run; see tests/fuzz/README.md.

#include <string>

#include "corpus_replay.hpp"
#include "fuzz_bodies.hpp"

namespace {

using coverd::fuzz::run_input;

TEST(jsonrpcFuzzCorpus, EveryFileUpholdsTheInvariants) {
  coverd::fuzz::replay_corpus("corpus-jsonrpc", coverd_fuzz_jsonrpc, 20);
}

TEST(jsonrpcFuzzCorpus, EdgeInputs) {
  run_input(coverd_fuzz_jsonrpc, "");
  run_input(coverd_fuzz_jsonrpc, "\r");
  run_input(coverd_fuzz_jsonrpc, std::string(64 * 1024, ' '));
  run_input(coverd_fuzz_jsonrpc, std::string(64 * 1024 + 1, ' '));
  run_input(coverd_fuzz_jsonrpc, std::string(30000, '[') + std::string(30000, ']'));
}

}  // namespace
