// Packed weight panels: the weight blob's companion file (docs/packed_weights.md).
//
// The GEMMs read each weight matrix W [n x k] as panels of kGemmPanel columns
// of W^T (sharp/ops/gemm.h PackWeights). codegen/sharp-pack writes those
// panels once, at conversion time, into a file of their own, so the engine's
// Init copies nothing: it points into this file, which (like the blob) may
// stay in read-only memory or flash. Why a companion and not a blob section:
// the blob stays the one format every tool reads; the panels are a derived,
// kernel-layout artefact that can be regenerated from it at any time.
//
// LoadPackedWeights validates the file in place (no copy, no heap, every
// field decoded as little-endian, every offset overflow-checked) and that it
// was made from `blob` (its CRC-32, size and layout hash): a mismatched pair
// is kPackBlobMismatch, not another network's panels.
#pragma once

#include <cstddef>
#include <cstdint>

#include "sharp/blob/blob_loader.h"
#include "sharp/status.h"

namespace sharp {

namespace pack {
inline constexpr uint8_t kMagic[8] = {'S', 'H', 'R', 'P', 'P', 'A', 'C', 'K'};
inline constexpr uint32_t kVersion = 1;
inline constexpr uint32_t kEndianMarker = 0x0A0B0C0Du;
inline constexpr uint32_t kHeaderSize = 128;
inline constexpr uint32_t kEntrySize = 104;
inline constexpr uint32_t kNameCapacity = 80;  // bytes, NUL included
inline constexpr uint32_t kAlignment = 64;
}  // namespace pack

// A companion file that passed LoadPackedWeights. Fixed size; a view into the
// caller's memory, which must outlive every engine initialised from it.
class PackedWeights {
 public:
  bool loaded() const { return base_ != nullptr; }
  const uint8_t* data() const { return base_; }
  uint64_t file_size() const { return file_size_; }
  uint32_t matrix_count() const { return count_; }
  // The panels of blob tensor `name` packed as [n x k], or null when the file
  // has no such matrix (or one of another shape).
  const float* Find(const char* name, int n, int k) const;
  void Reset();

 private:
  friend Status LoadPackedWeights(const void* data, size_t size, const WeightBlob& blob, PackedWeights* out);
  const uint8_t* base_ = nullptr;
  uint64_t file_size_ = 0;
  uint32_t count_ = 0;
};

// Validates [data, data + size) (size = the file's exact length) in this
// order: kInvalidArgument (null data or out, blob not loaded), kBlobPanelForm
// (`blob` is the single-file panel form: it needs no companion), kPackMisaligned, kPackTruncated (shorter than the header), kPackBadMagic,
// kPackWrongEndianness, kPackUnsupportedVersion, kPackBadHeader (sizes,
// offsets, trailing bytes), kPackTruncated (shorter than file_size),
// kPackCrcMismatch, kPackPanelMismatch (not this build's kGemmPanel),
// kPackBlobMismatch, kPackBadEntry. On failure *out is empty.
Status LoadPackedWeights(const void* data, size_t size, const WeightBlob& blob, PackedWeights* out);

}  // namespace sharp
