#pragma once
// GoogleTest side of the fuzz targets: runs every file of a committed corpus through the same
// entry function the libFuzzer binary uses, so each normal ctest run (GCC, no libFuzzer) checks
// the regression inputs. The entry functions abort on a violated invariant.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

namespace coverd::fuzz {

using Entry = int (*)(const std::uint8_t*, std::size_t);

inline void run_input(Entry entry, const std::string& bytes) {
  entry(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
}

// tests/fuzz/<name>, each file through `entry`; at least `min_files` of them.
inline void replay_corpus(const std::string& name, Entry entry, std::size_t min_files) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(COVERD_SOURCE_DIR) / "tests" / "fuzz" / name;
  ASSERT_TRUE(fs::is_directory(dir)) << dir;
  std::vector<fs::path> files;
  for (const auto& entry_file : fs::directory_iterator(dir))
    if (entry_file.is_regular_file()) files.push_back(entry_file.path());
  std::sort(files.begin(), files.end());
  EXPECT_GE(files.size(), min_files) << "the corpus " << dir << " has gone missing";
  for (const fs::path& file : files) {
    std::ifstream in(file, std::ios::binary);
    ASSERT_TRUE(in) << file;
    const std::string bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    // Printed first, so that an abort in the entry function names its input.
    std::cerr << name << ": " << file.filename().string() << " (" << bytes.size() << " bytes)\n";
    run_input(entry, bytes);
  }
}

}  // namespace coverd::fuzz
