// Runs every file of the committed fuzz corpus (tests/fuzz/corpus/) through the same entry
// function the libFuzzer target uses, so the corpus is checked by every normal ctest run
// (GCC, no libFuzzer). The entry function aborts on a violated invariant.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

#include "codec_fuzz_body.hpp"

namespace {

namespace fs = std::filesystem;

const fs::path kCorpus = fs::path(COVERD_SOURCE_DIR) / "tests" / "fuzz" / "corpus";

void run(const std::string& bytes) {
  coverd_fuzz_codec(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
}

TEST(codecFuzzCorpus, EveryFileUpholdsTheInvariants) {
  ASSERT_TRUE(fs::is_directory(kCorpus)) << kCorpus;
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(kCorpus)) {
    if (entry.is_regular_file()) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  EXPECT_GE(files.size(), 20u) << "the seed corpus has gone missing";
  for (const fs::path& file : files) {
    std::ifstream in(file, std::ios::binary);
    ASSERT_TRUE(in) << file;
    const std::string bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    // Printed first, so a crash (abort) in the entry function names its input.
    std::cerr << "corpus: " << file.filename().string() << " (" << bytes.size() << " bytes)\n";
    run(bytes);
  }
}

TEST(codecFuzzCorpus, EdgeInputs) {
  run("");
  run(std::string(1, '\0'));
  run("\r");
  run("\n");
  run(std::string(256, 'x'));
  run(std::string(5000, '\r'));
  run("T,1," + std::string(250, ','));
}

}  // namespace
