#include "sharp/blob/packed_weights.h"

#include <cstring>

#include "sharp/blob/crc32.h"
#include "sharp/ops/gemm.h"

// The panel form of the blob (blob_loader.cpp) checks its panel width against
// the layout's, which must be the GEMMs'.
static_assert(sharp::blob::kPanelWidth == static_cast<uint32_t>(sharp::ops::kGemmPanel),
              "layout.py PANEL_WIDTH differs from ops::kGemmPanel");

namespace sharp {
namespace {

uint32_t Le32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 | static_cast<uint32_t>(p[2]) << 16 |
         static_cast<uint32_t>(p[3]) << 24;
}
uint64_t Le64(const uint8_t* p) { return static_cast<uint64_t>(Le32(p)) | static_cast<uint64_t>(Le32(p + 4)) << 32; }

// Header field offsets (docs/packed_weights.md).
constexpr size_t kOffVersion = 8, kOffMarker = 12, kOffHeaderSize = 16, kOffPanel = 20, kOffCount = 24,
                 kOffEntrySize = 28, kOffTable = 32, kOffData = 40, kOffDataSize = 48, kOffFileSize = 56,
                 kOffBlobCrc = 64, kOffReserved0 = 68, kOffBlobSize = 72, kOffLayoutHash = 80, kOffReserved1 = 120;
// Entry field offsets.
constexpr size_t kEntN = 80, kEntK = 84, kEntOffset = 88, kEntBytes = 96;

constexpr uint32_t Swapped(uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xFF00u) | ((v << 8) & 0xFF0000u) | (v << 24);
}

}  // namespace

void PackedWeights::Reset() {
  base_ = nullptr;
  file_size_ = 0;
  count_ = 0;
}

const float* PackedWeights::Find(const char* name, int n, int k) const {
  if (base_ == nullptr || name == nullptr) return nullptr;
  for (uint32_t i = 0; i < count_; ++i) {
    const uint8_t* e = base_ + pack::kHeaderSize + static_cast<size_t>(i) * pack::kEntrySize;
    // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the NUL-terminated name (checked at load)
    if (std::strcmp(reinterpret_cast<const char*>(e), name) != 0) continue;
    if (static_cast<int64_t>(Le32(e + kEntN)) != n || static_cast<int64_t>(Le32(e + kEntK)) != k) return nullptr;
    // cppcheck-suppress invalidPointerCast ; little-endian binary32 panels, 64-byte offsets (checked at load)
    // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): aligned little-endian floats (checked at load)
    return reinterpret_cast<const float*>(base_ + Le64(e + kEntOffset));
  }
  return nullptr;
}

Status LoadPackedWeights(const void* data, size_t size, const WeightBlob& blob, PackedWeights* out) {
  if (out == nullptr) return Status::kInvalidArgument;
  out->Reset();
  if (data == nullptr || !blob.loaded()) return Status::kInvalidArgument;
  if (blob.panel_form()) return Status::kBlobPanelForm;  // it holds its own panels
  const uint8_t* p = static_cast<const uint8_t*>(data);
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the address's alignment is the check
  if (reinterpret_cast<uintptr_t>(p) % pack::kAlignment != 0) return Status::kPackMisaligned;
  if (size < pack::kHeaderSize) return Status::kPackTruncated;
  if (std::memcmp(p, pack::kMagic, sizeof pack::kMagic) != 0) return Status::kPackBadMagic;
  const uint32_t marker = Le32(p + kOffMarker);
  if (marker == Swapped(pack::kEndianMarker)) return Status::kPackWrongEndianness;
  if (marker != pack::kEndianMarker) return Status::kPackBadHeader;
  if (Le32(p + kOffVersion) != pack::kVersion) return Status::kPackUnsupportedVersion;

  const uint32_t count = Le32(p + kOffCount);
  const uint64_t table = Le64(p + kOffTable), data_off = Le64(p + kOffData), data_size = Le64(p + kOffDataSize),
                 file_size = Le64(p + kOffFileSize);
  // Every size is bounded by file_size, which is checked against `size` below;
  // each sum is checked before it is formed.
  const uint64_t table_end = table + static_cast<uint64_t>(count) * pack::kEntrySize;  // count < 2^32, entry 104
  if (Le32(p + kOffHeaderSize) != pack::kHeaderSize || Le32(p + kOffEntrySize) != pack::kEntrySize ||
      table != pack::kHeaderSize || Le32(p + kOffReserved0) != 0 || Le64(p + kOffReserved1) != 0 ||
      data_off % pack::kAlignment != 0 || data_off < table_end || data_off > file_size ||
      data_size > file_size - data_off || file_size - data_off - data_size != 4) {
    return Status::kPackBadHeader;
  }
  if (size < file_size) return Status::kPackTruncated;
  if (size > file_size) return Status::kPackBadHeader;
  if (blob::Crc32(0, p, file_size - 4) != Le32(p + file_size - 4)) return Status::kPackCrcMismatch;
  if (Le32(p + kOffPanel) != static_cast<uint32_t>(ops::kGemmPanel)) return Status::kPackPanelMismatch;
  const BlobHeaderInfo& h = blob.header();
  if (Le32(p + kOffBlobCrc) != h.crc32 || Le64(p + kOffBlobSize) != h.file_size ||
      Le64(p + kOffLayoutHash) != h.layout_hash) {
    return Status::kPackBlobMismatch;
  }
  // Entries: a NUL-terminated name, the panels' exact size, aligned,
  // increasing and inside the data section.
  uint64_t prev_end = data_off;
  for (uint32_t i = 0; i < count; ++i) {
    const uint8_t* e = p + table + static_cast<uint64_t>(i) * pack::kEntrySize;
    if (std::memchr(e, 0, pack::kNameCapacity) == nullptr || e[0] == 0) return Status::kPackBadEntry;
    const uint32_t n = Le32(e + kEntN), k = Le32(e + kEntK);
    const uint64_t off = Le64(e + kEntOffset), nbytes = Le64(e + kEntBytes);
    if (n == 0 || k == 0 || n > (1u << 20) || k > (1u << 20)) return Status::kPackBadEntry;
    const uint64_t panels = (static_cast<uint64_t>(n) + ops::kGemmPanel - 1) / ops::kGemmPanel;
    if (nbytes != panels * ops::kGemmPanel * k * sizeof(float)) return Status::kPackBadEntry;
    if (off % pack::kAlignment != 0 || off < prev_end || off > data_off + data_size ||
        nbytes > data_off + data_size - off) {
      return Status::kPackBadEntry;
    }
    prev_end = off + nbytes;
  }
  out->base_ = p;
  out->file_size_ = file_size;
  out->count_ = count;
  return Status::kOk;
}

}  // namespace sharp
