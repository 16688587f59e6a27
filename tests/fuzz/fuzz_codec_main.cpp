// libFuzzer entry for the Khepera codec; all the work is in codec_fuzz_body.cpp.

#include <cstddef>
#include <cstdint>

#include "codec_fuzz_body.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return coverd_fuzz_codec(data, size);
}
