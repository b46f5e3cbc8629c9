// Building weight blobs (docs/blob_format.md) in C++ for tests.
//
// A BlobSpec is the editable description of a blob: header fields, config
// entries and tensor entries with their values. MakeValidSpec gives a valid
// one for any ModelConfig (deterministic pseudo-random values); tests edit it
// (drop, duplicate, reorder, resize, rename entries...) and Serialize() lays
// it out exactly as the Python writer does, computing counts, offsets, sizes,
// config_hash and CRC. Header numbers (counts, offsets, sizes, hashes) are
// edited afterwards on the bytes with PutU32/PutU64, and Reseal() (or
// RecomputeCrc / RecomputeConfigHash alone) makes the checks that come before
// the targeted one pass again, so each broken blob reaches exactly its check.
//
// This is an independent implementation of the format (it shares only the
// generated table and the checksum functions with the loader); the layout
// signature is built as a std::string here, incrementally in the loader.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sharp/blob/layout.generated.h"
#include "sharp/model_config.h"

namespace sharp::testing {

// An owning byte buffer whose data() is 64-byte aligned plus `misalign`, and
// whose last byte is the last byte of its heap allocation (so AddressSanitizer
// reports any read past size()).
class AlignedBuffer {
 public:
  AlignedBuffer() = default;
  explicit AlignedBuffer(size_t size, size_t misalign = 0);  // zero-filled
  AlignedBuffer(const uint8_t* bytes, size_t size, size_t misalign = 0);
  AlignedBuffer(const AlignedBuffer& other);
  AlignedBuffer& operator=(const AlignedBuffer& other);
  AlignedBuffer(AlignedBuffer&&) noexcept = default;
  AlignedBuffer& operator=(AlignedBuffer&&) noexcept = default;

  uint8_t* data() { return storage_.get() + misalign_; }
  const uint8_t* data() const { return storage_.get() + misalign_; }
  size_t size() const { return size_; }
  size_t misalign() const { return misalign_; }
  uint8_t& operator[](size_t i) { return data()[i]; }
  uint8_t operator[](size_t i) const { return data()[i]; }
  // A copy of this content at another misalignment.
  AlignedBuffer Realigned(size_t misalign) const { return AlignedBuffer(data(), size(), misalign); }
  // Keeps the first min(size, new_size) bytes; new bytes are zero.
  void Resize(size_t new_size);

 private:
  struct Free {
    void operator()(uint8_t* p) const;
  };
  std::unique_ptr<uint8_t[], Free> storage_;
  size_t size_ = 0;
  size_t misalign_ = 0;
};

// Byte offsets of the format, written out again from the doc.
namespace blob_offsets {
inline constexpr size_t kMagic = 0, kVersion = 8, kEndianMarker = 12, kHeaderSize = 16,
                        kAlignment = 20, kConfigCount = 24, kTensorCount = 28, kConfigOffset = 32,
                        kTableOffset = 40, kDataOffset = 48, kDataSize = 56, kFileSize = 64,
                        kConfigHash = 72, kLayoutHash = 80, kProducer = 88, kReserved = 120;
// Within a config entry.
inline constexpr size_t kCfgKey = 0, kCfgType = 32, kCfgReserved = 36, kCfgValue = 40;
// Within a tensor entry.
inline constexpr size_t kTenName = 0, kTenDtype = 80, kTenNdim = 84, kTenDims = 88,
                        kTenOffset = 104, kTenNbytes = 112, kTenReserved = 120;
}  // namespace blob_offsets

struct ConfigEntrySpec {
  std::string key;  // written NUL padded into 32 bytes (at most 32 bytes are written)
  uint32_t type = 0;
  uint32_t reserved = 0;
  std::array<uint8_t, 24> value{};

  static ConfigEntrySpec Int(const std::string& key, int64_t v);
  static ConfigEntrySpec Float(const std::string& key, double v);
  static ConfigEntrySpec String(const std::string& key, const std::string& v);  // <= 24 bytes written
};

struct TensorEntrySpec {
  std::string name;  // written NUL padded into 80 bytes (at most 80 bytes are written)
  uint32_t dtype = sharp::blob::kDtypeF32;
  uint32_t ndim = 0;
  std::array<uint32_t, 4> dims{};
  std::vector<float> values;  // the data written (its own length, whatever the dims say)
  std::optional<uint64_t> offset;  // default: where Serialize puts the data
  std::optional<uint64_t> nbytes;  // default: 4 * values.size()
  uint64_t reserved = 0;
};

struct BlobSpec {
  std::array<uint8_t, 8> magic{'S', 'H', 'A', 'R', 'P', 'W', 'B', '\0'};
  uint32_t version = sharp::blob::kFormatVersion;
  uint32_t endian_marker = sharp::blob::kEndianMarker;
  uint32_t header_size = sharp::blob::kHeaderSize;
  uint32_t alignment = sharp::blob::kAlignment;
  std::string producer = "sharp-test blob_builder";  // at most 32 bytes are written
  uint64_t layout_hash = 0;
  std::array<uint8_t, 8> reserved{};
  std::vector<ConfigEntrySpec> config;
  std::vector<TensorEntrySpec> tensors;

  // Index of the tensor entry named `name`, or -1.
  int FindTensor(const std::string& name) const;
  int FindConfig(const std::string& key) const;
};

// The config entries of `config`, in CONFIG_KEYS order.
std::vector<ConfigEntrySpec> ConfigEntriesFor(const sharp::ModelConfig& config);
// The tensors of `config` (enabled ones, table order, resolved shapes) with
// deterministic pseudo-random values in [-1, 1) derived from `seed`.
std::vector<TensorEntrySpec> TensorEntriesFor(const sharp::ModelConfig& config, uint32_t seed);
// The resolved shape of kTensorTable[index] under `config`.
std::vector<uint32_t> ResolvedShape(size_t table_index, const sharp::ModelConfig& config);
bool TensorEnabled(size_t table_index, const sharp::ModelConfig& config);

// "name:f32:d0xd1\n" per enabled tensor, table order; and its FNV-1a 64.
// panel > 0: the panel form's, whose GEMM weights read "name:p<panel>:...".
std::string LayoutSignature(const sharp::ModelConfig& config, uint32_t panel = 0);
uint64_t LayoutHash(const sharp::ModelConfig& config, uint32_t panel = 0);

BlobSpec MakeValidSpec(const sharp::ModelConfig& config, uint32_t seed = 1);
// The same blob in the single-file panel form of width `panel`: magic
// SHARPWP, the width in the first reserved bytes, every GEMM weight's values
// replaced by its panels (dtype kDtypeF32Panels), the panel layout hash.
BlobSpec MakeValidPanelSpec(const sharp::ModelConfig& config, uint32_t seed = 1,
                            uint32_t panel = sharp::blob::kPanelWidth);
// W [n x k] (row-major) as panels of `panel` columns of W^T, zero past n.
std::vector<float> PanelsOf(const std::vector<float>& w, uint32_t n, uint32_t k, uint32_t panel);

// Lays the spec out as the writer does: config entries, tensor table, data
// at the first multiple of 64 after the table, each tensor's values at the
// next multiple of 64 (zero gaps), data_size rounded up to 64, config_hash,
// layout_hash = spec.layout_hash, CRC trailer.
AlignedBuffer Serialize(const BlobSpec& spec, size_t misalign = 0);
inline AlignedBuffer BuildValidBlob(const sharp::ModelConfig& config, uint32_t seed = 1) {
  return Serialize(MakeValidSpec(config, seed));
}

// The spec's tensor values, concatenated in entry order as little-endian
// float32 (the `.expected` format of the round-trip fixture).
std::vector<uint8_t> ExpectedTensorBytes(const BlobSpec& spec);

// ---- Byte-level edits --------------------------------------------------------
uint32_t GetU32(const AlignedBuffer& b, size_t offset);
uint64_t GetU64(const AlignedBuffer& b, size_t offset);
void PutU32(AlignedBuffer* b, size_t offset, uint32_t v);
void PutU64(AlignedBuffer* b, size_t offset, uint64_t v);
// Start of config entry i / tensor entry i (table_offset as the header says now).
size_t ConfigEntryOffset(size_t i);
size_t TensorEntryOffset(const AlignedBuffer& b, size_t i);
// config_hash := FNV-1a 64 of the config_count entries the header announces.
void RecomputeConfigHash(AlignedBuffer* b);
// The last 4 bytes := CRC-32 of all the bytes before them.
void RecomputeCrc(AlignedBuffer* b);
// Both (config hash first: the CRC covers it).
void Reseal(AlignedBuffer* b);

}  // namespace sharp::testing
