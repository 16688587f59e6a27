// The config and world fuzz corpora (tests/fuzz/corpus-config, corpus-world) replayed through
// the fuzz bodies with every ctest run; see tests/fuzz/README.md.

#include <string>

#include "corpus_replay.hpp"
#include "fuzz_bodies.hpp"

namespace {

using coverd::fuzz::replay_corpus;
using coverd::fuzz::run_input;

TEST(configFuzzCorpus, EveryFileUpholdsTheInvariants) {
  replay_corpus("corpus-config", coverd_fuzz_config, 5);
}

TEST(worldFuzzCorpus, EveryFileUpholdsTheInvariants) {
  replay_corpus("corpus-world", coverd_fuzz_world, 5);
}

TEST(inputFuzzBodies, EdgeInputs) {
  for (const auto entry : {coverd_fuzz_config, coverd_fuzz_world}) {
    run_input(entry, "");
    run_input(entry, std::string(1, '\0'));
    run_input(entry, "{}");
    run_input(entry, "[]");
    run_input(entry, std::string(20000, '['));
    run_input(entry, "\n\n\n{\"a\": \xff}");
  }
}

}  // namespace
