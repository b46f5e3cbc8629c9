// libFuzzer target: the blob loader on edits of a VALID blob (the mutator-
// friendly variant of fuzz_blob_loader). Raw bytes rarely get past the CRC;
// here the input is an edit script applied to a valid tiny-configuration blob
// (tests/cpp/support/blob_builder.h, ~0.7 MB, in a reused buffer), plain or
// in the single-file panel form, which is
// then resealed (config hash and CRC recomputed) unless the script says not
// to, so the structural
// checks behind the CRC (config entries, tensor table, offsets, shapes,
// layout hash) see the mutations.
//
// Script: byte 0 = flags (bit 0: do not reseal; bit 1: multi-agent blob;
// bit 2: the panel form),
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
#include "sharp/blob/crc32.h"
#include "support/blob_builder.h"

namespace {

using sharp::testing::AlignedBuffer;

const AlignedBuffer& Valid(bool multi_agent, bool panel_form) {
  using sharp::testing::MakeValidPanelSpec;
  using sharp::testing::Serialize;
  static const AlignedBuffer sa = sharp::testing::BuildValidBlob(sharp::fuzz::kTinyConfig, 3);
  static const AlignedBuffer ma = sharp::testing::BuildValidBlob(sharp::fuzz::kTinyMaConfig, 5);
  static const AlignedBuffer sa_panels = Serialize(MakeValidPanelSpec(sharp::fuzz::kTinyConfig, 3));
  static const AlignedBuffer ma_panels = Serialize(MakeValidPanelSpec(sharp::fuzz::kTinyMaConfig, 5));
  if (panel_form) return multi_agent ? ma_panels : sa_panels;
  return multi_agent ? ma : sa;
}

constexpr size_t kMaxGrowth = 1 << 16;  // an edit may append up to 32 KiB, 64 edits at most: capped here

uint64_t GetLe(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
  return v;
}

void Put(sharp::fuzz::Arena* b, size_t off, uint64_t v, int bytes) {
  for (int i = 0; i < bytes && off + i < b->size(); ++i) b->data()[off + i] = static_cast<uint8_t>(v >> (8 * i));
}

// config_hash := FNV-1a 64 of the config entries the header announces (cut at
// the end), then the CRC trailer: what the writer computes.
void Reseal(sharp::fuzz::Arena* b) {
  uint8_t* d = b->data();
  const size_t n = b->size();
  uint64_t entries = GetLe(d + sharp::testing::blob_offsets::kConfigCount, 4) * 64;
  if (entries > n - 128) entries = n - 128;
  Put(b, sharp::testing::blob_offsets::kConfigHash,
      sharp::blob::Fnv1a64(sharp::blob::kFnv1a64Offset, d + 128, static_cast<size_t>(entries)), 8);
  Put(b, n - 4, sharp::blob::Crc32(0, d, n - 4), 4);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static sharp::fuzz::Arena b;
  sharp::fuzz::ByteReader in(data, size);
  const uint8_t flags = in.U8();
  const AlignedBuffer& valid = Valid((flags & 2) != 0, (flags & 4) != 0);
  b.Hold(valid.data(), valid.size(), valid.size() + kMaxGrowth);
  // Header, config entries and tensor table: everything before the data.
  const size_t region = static_cast<size_t>(GetLe(valid.data() + sharp::testing::blob_offsets::kDataOffset, 8));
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
        b.data()[off] ^= in.U8();
        break;
      }
      case 5: {
        const int64_t delta = static_cast<int16_t>(in.U16());
        int64_t n = static_cast<int64_t>(b.size()) + delta;
        n = n < 0 ? 0 : n;
        const int64_t cap = static_cast<int64_t>(valid.size() + kMaxGrowth);
        b.SetSize(static_cast<size_t>(n > cap ? cap : n));
        break;
      }
      case 6: b.SetSize(b.size() * in.U8() / 256); break;
      default: {
        const size_t from = in.U16() % region, to = in.U16() % region;
        if (from + 4 <= b.size()) Put(&b, to, GetLe(b.data() + from, 4), 4);
        break;
      }
    }
  }
  if ((flags & 1) == 0 && b.size() >= 128 + 4) Reseal(&b);
  // Both tiny variants: one matches, the other must say kBlobVariantMismatch or earlier.
  sharp::fuzz::CheckBlobBuffer(b.data(), b.size(), {&sharp::fuzz::kTinyConfig, &sharp::fuzz::kTinyMaConfig});
  return 0;
}
