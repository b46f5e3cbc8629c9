// Loading a weight blob (docs/blob_format.md) held in caller-provided memory.
//
// The loader never copies tensor data: it validates the blob in place (RAM,
// or a flash-resident `alignas(64) const uint8_t[]`) against the compiled
// ModelConfig, in the documented order of checks, and hands out pointers into
// it. It never allocates, throws or aborts; every field is decoded byte by
// byte as little-endian and every size/offset computation is overflow-checked,
// so hostile input yields a status, not undefined behaviour.
//
// Both read the two forms of docs/blob_format.md: the plain blob, and the
// single-file panel form whose GEMM weights are stored as the panels the GEMMs
// read (sharp/ops/gemm.h), which the engine uses in place with no second file.
// Two entry points:
//   LoadWeightBlob     - everything, against a ModelConfig: the engine's path.
//   InspectWeightBlob  - the container only (size, magic, endianness, header,
//                        version, CRC, config-entry structure), without a
//                        ModelConfig: for tools that print a blob's summary.
#pragma once

#include <cstddef>
#include <cstdint>

#include "sharp/blob/layout.generated.h"
#include "sharp/model_config.h"
#include "sharp/status.h"

namespace sharp {

namespace blob {
// Bytes of the header's free-text producer field.
inline constexpr uint32_t kProducerCapacity = 32;
}  // namespace blob

// Header fields of a validated blob. header_size, alignment and
// config_offset are not repeated: validation fixes them to 128, 64 and 128.
struct BlobHeaderInfo {
  uint32_t version;
  uint32_t config_count;
  uint32_t tensor_count;
  uint32_t panel;  // 0: the plain form; the panel form: its panel width (blob::kPanelWidth)
  uint64_t table_offset;
  uint64_t data_offset;
  uint64_t data_size;
  uint64_t file_size;  // bytes of the blob, = the size the caller passed
  uint64_t config_hash;
  uint64_t layout_hash;
  uint32_t crc32;                               // the trailer
  char producer[blob::kProducerCapacity + 1];  // always NUL-terminated
};

// One decoded config entry (InspectWeightBlob).
struct BlobConfigEntryInfo {
  char key[blob::kConfigKeyCapacity];  // NUL-terminated (validated)
  uint32_t type;                       // blob::ConfigType value, or whatever the blob says
  int64_t int_value;                   // type kInt, else 0
  double float_value;                  // type kFloat, else 0
  char string_value[blob::kConfigValueCapacity];  // type kString (NUL-terminated), else ""
};

// One decoded tensor-table entry (InspectWeightBlob), as stored.
struct BlobTensorEntryInfo {
  char name[blob::kTensorNameCapacity + 1];  // always NUL-terminated (cut at 80 bytes)
  uint32_t dtype;
  uint32_t ndim;
  uint32_t dims[blob::kMaxDims];
  uint64_t offset;
  uint64_t nbytes;
};

struct TensorShape {
  uint32_t ndim;                  // 0 = scalar
  uint32_t dims[blob::kMaxDims];  // unused ones 0
  uint64_t numel() const {
    uint64_t n = 1;
    for (uint32_t i = 0; i < ndim && i < blob::kMaxDims; ++i) n *= dims[i];
    return n;
  }
};

// A blob whose container passed InspectWeightBlob's checks. Fixed size; a
// view into the caller's memory, which must outlive it.
class BlobView {
 public:
  bool valid() const { return base_ != nullptr; }
  const uint8_t* data() const { return base_; }
  const BlobHeaderInfo& header() const { return header_; }

  // kInvalidArgument for a null `out`, an empty view or index >= config_count.
  Status ConfigEntry(uint32_t index, BlobConfigEntryInfo* out) const;
  // kInvalidArgument as above (index >= tensor_count). Tensor entries are not
  // validated by InspectWeightBlob: this fills `out` and returns
  // kBlobBadTensorEntry for a malformed entry (name without NUL, ndim > 4,
  // unused dims not 0, nbytes != 4 x product(dims), reserved not 0), else kOk.
  Status TensorEntry(uint32_t index, BlobTensorEntryInfo* out) const;

  void Reset();

 private:
  friend Status InspectWeightBlob(const void* data, size_t size, BlobView* out);
  const uint8_t* base_ = nullptr;
  BlobHeaderInfo header_{};
};

// A blob validated against a ModelConfig: one pointer per compiled tensor.
// Fixed size (no heap); a view into the caller's memory, which must outlive it.
// Default-constructed (or after a failed load) it is empty.
class WeightBlob {
 public:
  bool loaded() const { return base_ != nullptr; }

  // The tensor's float32 data (64-byte aligned, row-major), or nullptr when
  // the blob is empty, the tensor's feature is off in the configuration, or
  // the blob is the panel form and the tensor a GEMM weight (see panels()).
  const float* tensor(blob::TensorId id) const { return !panel_form() || !Gemm(id) ? Stored(id) : nullptr; }
  // The panel form's panels of GEMM weight `id` ([dims[0] x rest] packed as
  // sharp/ops/gemm.h PackWeights does), or nullptr (the plain form, another tensor).
  const float* panels(blob::TensorId id) const { return panel_form() && Gemm(id) ? Stored(id) : nullptr; }
  bool panel_form() const { return header_.panel != 0; }
  // The tensor's shape resolved with the loaded configuration; {0, {0,0,0,0}}
  // when the blob holds no such tensor (then numel(id) is 0, not 1).
  TensorShape shape(blob::TensorId id) const;
  uint64_t numel(blob::TensorId id) const { return Stored(id) != nullptr ? shape(id).numel() : 0; }

  const BlobHeaderInfo& header() const { return header_; }
  const char* producer() const { return header_.producer; }
  uint64_t file_size() const { return header_.file_size; }
  uint32_t tensor_count() const { return header_.tensor_count; }  // entries in the blob
  uint32_t config_count() const { return header_.config_count; }
  const uint8_t* data() const { return base_; }

  void Reset();

 private:
  friend Status LoadWeightBlob(const void* data, size_t size, const ModelConfig& config,
                               WeightBlob* out);
  const float* Stored(blob::TensorId id) const {
    const size_t i = static_cast<size_t>(id);
    return i < blob::kTensorCount ? ptrs_[i] : nullptr;
  }
  static bool Gemm(blob::TensorId id) {
    const size_t i = static_cast<size_t>(id);
    return i < blob::kTensorCount && blob::kTensorTable[i].gemm;
  }
  const uint8_t* base_ = nullptr;
  BlobHeaderInfo header_{};
  uint32_t symbols_[8] = {};  // size of each blob::DimSymbol (kOne = 1)
  const float* ptrs_[blob::kTensorCount] = {};
};

// Validates the blob (either form) at [data, data + size) against `config` in
// the order of docs/blob_format.md and returns the first failure's status. `size` must be
// the blob's exact length (its header's file_size; `NAME_size` of an
// --emit-cpp array): fewer bytes are kBlobTruncated, more kBlobTrailingBytes
// (pass the blob's own size, not that of the flash region holding it).
//
// Argument checks come first (kInvalidArgument): null `data` or `out`, and a
// `config` the generated table cannot describe (null preset, depths other than
// blob::kArch*Depth, a symbolic size < 1 or a resolved dimension > 2^32-1).
//
// On success `*out` views the blob; on any failure `*out` is empty (unless
// `out` is null). No heap allocation, no exceptions, no writes to `data`.
Status LoadWeightBlob(const void* data, size_t size, const ModelConfig& config, WeightBlob* out);

// The container checks of LoadWeightBlob, without a ModelConfig: null,
// alignment, exact size, magic, endianness, header, version, CRC, config hash
// and config-entry structure (the same statuses). On success `*out` lets a
// tool read the header, the config entries and the tensor table.
Status InspectWeightBlob(const void* data, size_t size, BlobView* out);

}  // namespace sharp
