// libFuzzer entry for one of the bodies in fuzz_bodies.hpp, chosen at build time by
// COVERD_FUZZ_ENTRY (tests/fuzz/CMakeLists.txt).

#include <cstddef>
#include <cstdint>

#include "fuzz_bodies.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return COVERD_FUZZ_ENTRY(data, size);
}
