// libFuzzer target: the blob loader on arbitrary bytes, copied into a 64-byte
// aligned buffer whose bytes past the input are poisoned (so ASan sees any
// read past it). Checks: fuzz_blob_checks.h. Seeds: header prefixes of
// real blobs (tests/data/fuzz_corpus/blob_loader/).
#include <cstddef>
#include <cstdint>

#include "fuzz_blob_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static sharp::fuzz::Arena buf;
  buf.Hold(data, size, size);
  sharp::fuzz::CheckBlobBuffer(buf.data(), buf.size());
  return 0;
}
