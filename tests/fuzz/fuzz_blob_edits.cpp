// libFuzzer target: the blob loader on edits of a VALID blob (the mutator-
// friendly variant of fuzz_blob_loader). Raw bytes rarely get past the CRC;
// here the input is an edit script applied to a valid tiny-configuration blob
// (tests/cpp/support/blob_builder.h, ~0.7 MB), which is then resealed (config
// hash and CRC recomputed) unless the script says not to, so the structural
// checks behind the CRC (config entries, tensor table, offsets, shapes,
// layout hash) see the mutations.
//
// Script: byte 0 = flags (bit 0: do not reseal; bit 1: multi-agent blob),
// then edits until the input ends, each a kind byte and its operands:
//   kind % 8 in 0..2: an 8-, 32- or 64-bit value at an offset in the header,
//                     config entries or tensor table (u16 % that region);
//   3:  a 32-bit value at any offset (u32 % size);
//   4:  one byte of the first 64 KiB xor-ed with a mask;
//   5:  size changed by a signed 16-bit delta (bytes appended are zero);
//   6:  size cut to a fraction (u8 / 256);
//   7:  a 32-bit value copied from one table entry to another.
// Checks: fuzz_blob_checks.h.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_blob_checks.h"
#include "fuzz_common.h"
#include "support/blob_builder.h"

namespace {

using sharp::testing::AlignedBuffer;

const AlignedBuffer& Valid(bool multi_agent) {
  static const AlignedBuffer sa = sharp::testing::BuildValidBlob(sharp::fuzz::kTinyConfig, 3);
  static const AlignedBuffer ma = sharp::testing::BuildValidBlob(sharp::fuzz::kTinyMaConfig, 5);
  return multi_agent ? ma : sa;
}

void Put(AlignedBuffer* b, size_t off, uint64_t v, int bytes) {
  for (int i = 0; i < bytes && off + i < b->size(); ++i) (*b)[off + i] = static_cast<uint8_t>(v >> (8 * i));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  sharp::fuzz::ByteReader in(data, size);
  const uint8_t flags = in.U8();
  AlignedBuffer b = Valid((flags & 2) != 0);
  // Header, config entries and tensor table: everything before the data.
  const size_t region = static_cast<size_t>(sharp::testing::GetU64(b, sharp::testing::blob_offsets::kDataOffset));
  int edits = 0;
  while (!in.empty() && edits++ < 64) {
    const uint8_t kind = in.U8() % 8;
    if (b.size() == 0) break;
    switch (kind) {
      case 0: Put(&b, in.U16() % region, in.U8(), 1); break;
      case 1: Put(&b, in.U16() % region, in.U32(), 4); break;
      case 2: Put(&b, in.U16() % region, in.U64(), 8); break;
      case 3: Put(&b, in.U32() % b.size(), in.U32(), 4); break;
      case 4: {
        const size_t off = in.U16() % b.size();
        b[off] ^= in.U8();
        break;
      }
      case 5: {
        const int64_t delta = static_cast<int16_t>(in.U16());
        const int64_t n = static_cast<int64_t>(b.size()) + delta;
        b.Resize(static_cast<size_t>(n < 0 ? 0 : n));
        break;
      }
      case 6: b.Resize(b.size() * in.U8() / 256); break;
      default: {
        const size_t from = in.U16() % region, to = in.U16() % region;
        if (from + 4 <= b.size()) Put(&b, to, sharp::testing::GetU32(b, from), 4);
        break;
      }
    }
  }
  // Reseal: config hash over the entries the header announces (cut at the
  // buffer's end), then the CRC trailer.
  if ((flags & 1) == 0 && b.size() >= 128 + 4) sharp::testing::Reseal(&b);
  sharp::fuzz::CheckBlobBuffer(b.data(), b.size());
  return 0;
}
