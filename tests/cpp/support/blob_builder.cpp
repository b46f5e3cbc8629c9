#include "support/blob_builder.h"

#include <algorithm>
#include <cstring>
#include <new>
#include <stdexcept>

#include "sharp/blob/crc32.h"

namespace sharp::testing {
namespace {

namespace bo = blob_offsets;
using sharp::blob::ConfigType;
using sharp::blob::DimSymbol;
using sharp::blob::kTensorTable;

constexpr size_t kAlign = 64;

size_t AlignUp(size_t v) { return (v + kAlign - 1) / kAlign * kAlign; }

void WriteLe(uint8_t* p, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
uint64_t ReadLe(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= uint64_t{p[i]} << (8 * i);
  return v;
}

void WriteString(uint8_t* p, const std::string& s, size_t capacity) {
  std::memcpy(p, s.data(), std::min(s.size(), capacity));
}

int64_t SymbolValue(DimSymbol s, const sharp::ModelConfig& c) {
  switch (s) {
    case DimSymbol::kOne: return 1;
    case DimSymbol::kEmbedDim: return c.embed_dim;
    case DimSymbol::kNumModes: return c.num_modes;
    case DimSymbol::kFutureSteps: return c.future_steps;
    case DimSymbol::kMlpHidden: return c.mlp_hidden;
    case DimSymbol::kActorTypes: return c.actor_types;
    case DimSymbol::kHistFeatures: return c.hist_features;
    case DimSymbol::kPoseFeatures: return c.pose_features;
  }
  throw std::logic_error("unknown DimSymbol");
}

// splitmix64: deterministic, platform-independent.
uint64_t SplitMix(uint64_t* state) {
  uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Index in kTensorTable of `name`, or -1.
int FindTableIndex(const std::string& name) {
  for (size_t i = 0; i < sharp::blob::kTensorCount; ++i) {
    if (name == kTensorTable[i].name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace

// ---- AlignedBuffer ---------------------------------------------------------------
void AlignedBuffer::Free::operator()(uint8_t* p) const {
  ::operator delete[](p, std::align_val_t{kAlign});
}

AlignedBuffer::AlignedBuffer(size_t size, size_t misalign)
    : storage_(static_cast<uint8_t*>(::operator new[](std::max<size_t>(size + misalign, 1),
                                                      std::align_val_t{kAlign}))),
      size_(size),
      misalign_(misalign) {
  std::memset(storage_.get(), 0, std::max<size_t>(size + misalign, 1));
}

AlignedBuffer::AlignedBuffer(const uint8_t* bytes, size_t size, size_t misalign)
    : AlignedBuffer(size, misalign) {
  if (size > 0) std::memcpy(data(), bytes, size);
}

AlignedBuffer::AlignedBuffer(const AlignedBuffer& other)
    : AlignedBuffer(other.data(), other.size(), other.misalign()) {}

AlignedBuffer& AlignedBuffer::operator=(const AlignedBuffer& other) {
  if (this != &other) *this = AlignedBuffer(other);
  return *this;
}

void AlignedBuffer::Resize(size_t new_size) {
  AlignedBuffer grown(new_size, misalign_);
  if (std::min(size_, new_size) > 0) std::memcpy(grown.data(), data(), std::min(size_, new_size));
  *this = std::move(grown);
}

// ---- Specs ------------------------------------------------------------------------
ConfigEntrySpec ConfigEntrySpec::Int(const std::string& key, int64_t v) {
  ConfigEntrySpec e;
  e.key = key;
  e.type = static_cast<uint32_t>(ConfigType::kInt);
  WriteLe(e.value.data(), static_cast<uint64_t>(v), 8);
  return e;
}

ConfigEntrySpec ConfigEntrySpec::Float(const std::string& key, double v) {
  ConfigEntrySpec e;
  e.key = key;
  e.type = static_cast<uint32_t>(ConfigType::kFloat);
  uint64_t bits;
  std::memcpy(&bits, &v, 8);
  WriteLe(e.value.data(), bits, 8);
  return e;
}

ConfigEntrySpec ConfigEntrySpec::String(const std::string& key, const std::string& v) {
  ConfigEntrySpec e;
  e.key = key;
  e.type = static_cast<uint32_t>(ConfigType::kString);
  WriteString(e.value.data(), v, e.value.size());
  return e;
}

int BlobSpec::FindTensor(const std::string& name) const {
  for (size_t i = 0; i < tensors.size(); ++i) {
    if (tensors[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int BlobSpec::FindConfig(const std::string& key) const {
  for (size_t i = 0; i < config.size(); ++i) {
    if (config[i].key == key) return static_cast<int>(i);
  }
  return -1;
}

std::vector<ConfigEntrySpec> ConfigEntriesFor(const sharp::ModelConfig& c) {
  using E = ConfigEntrySpec;
  // Written out by hand from the doc's key list; the test that loads the
  // result checks it against the generated kConfigKeys.
  return {
      E::String("preset", c.preset),
      E::Int("embed_dim", c.embed_dim),
      E::Int("num_heads", c.num_heads),
      E::Int("mlp_hidden", c.mlp_hidden),
      E::Int("num_modes", c.num_modes),
      E::Int("future_steps", c.future_steps),
      E::Int("history_steps", c.history_steps),
      E::Int("actor_types", c.actor_types),
      E::Int("hist_features", c.hist_features),
      E::Int("pose_features", c.pose_features),
      E::Int("lane_points", c.lane_points),
      E::Int("encoder_depth", c.encoder_depth),
      E::Int("decoder_depth", c.decoder_depth),
      E::Int("target_depth", c.target_depth),
      E::Int("interaction_depth", c.interaction_depth),
      E::Int("target_offset", c.target_offset),
      E::Int("biased_interaction", c.biased_interaction),
      E::Int("multi_agent", c.multi_agent),
      E::Float("frame_rate", c.frame_rate),
      E::Float("radius", c.radius),
  };
}

bool TensorEnabled(size_t table_index, const sharp::ModelConfig& config) {
  const auto& spec = kTensorTable[table_index];
  const int64_t depth = spec.depth == sharp::blob::DepthKey::kEncoder       ? config.encoder_depth
                        : spec.depth == sharp::blob::DepthKey::kDecoder     ? config.decoder_depth
                        : spec.depth == sharp::blob::DepthKey::kTarget      ? config.target_depth
                        : spec.depth == sharp::blob::DepthKey::kInteraction ? config.interaction_depth
                                                                            : int64_t{1} << 40;
  if (!(depth > spec.layer)) return false;
  switch (spec.feature) {
    case sharp::blob::Feature::kAlways: return true;
    case sharp::blob::Feature::kBiasedInteraction: return config.biased_interaction != 0;
    case sharp::blob::Feature::kMultiAgent: return config.multi_agent != 0;
  }
  return false;
}

std::vector<uint32_t> ResolvedShape(size_t table_index, const sharp::ModelConfig& config) {
  const auto& spec = kTensorTable[table_index];
  std::vector<uint32_t> shape;
  for (uint32_t k = 0; k < spec.ndim; ++k) {
    shape.push_back(static_cast<uint32_t>(SymbolValue(spec.dims[k].symbol, config) *
                                          spec.dims[k].multiplier));
  }
  return shape;
}

std::vector<TensorEntrySpec> TensorEntriesFor(const sharp::ModelConfig& config, uint32_t seed) {
  std::vector<TensorEntrySpec> out;
  uint64_t state = 0x5EED000000000000ull ^ seed;
  for (size_t i = 0; i < sharp::blob::kTensorCount; ++i) {
    if (!TensorEnabled(i, config)) continue;
    TensorEntrySpec t;
    t.name = kTensorTable[i].name;
    const std::vector<uint32_t> shape = ResolvedShape(i, config);
    t.ndim = static_cast<uint32_t>(shape.size());
    size_t numel = 1;
    for (size_t k = 0; k < shape.size(); ++k) {
      t.dims[k] = shape[k];
      numel *= shape[k];
    }
    t.values.resize(numel);
    for (float& v : t.values) {
      // 24 random mantissa bits -> [-1, 1).
      v = static_cast<float>(static_cast<int32_t>(SplitMix(&state) >> 40) - (1 << 23)) /
          static_cast<float>(1 << 23);
    }
    out.push_back(std::move(t));
  }
  return out;
}

std::string LayoutSignature(const sharp::ModelConfig& config, uint32_t panel) {
  std::string s;
  for (size_t i = 0; i < sharp::blob::kTensorCount; ++i) {
    if (!TensorEnabled(i, config)) continue;
    s += kTensorTable[i].name;
    s += panel != 0 && kTensorTable[i].gemm ? ":p" + std::to_string(panel) + ":" : std::string(":f32:");
    const std::vector<uint32_t> shape = ResolvedShape(i, config);
    for (size_t k = 0; k < shape.size(); ++k) {
      if (k > 0) s += 'x';
      s += std::to_string(shape[k]);
    }
    s += '\n';
  }
  return s;
}

uint64_t LayoutHash(const sharp::ModelConfig& config, uint32_t panel) {
  const std::string s = LayoutSignature(config, panel);
  return sharp::blob::Fnv1a64(sharp::blob::kFnv1a64Offset, s.data(), s.size());
}

BlobSpec MakeValidSpec(const sharp::ModelConfig& config, uint32_t seed) {
  BlobSpec spec;
  spec.config = ConfigEntriesFor(config);
  spec.tensors = TensorEntriesFor(config, seed);
  spec.layout_hash = LayoutHash(config);
  return spec;
}

std::vector<float> PanelsOf(const std::vector<float>& w, uint32_t n, uint32_t k, uint32_t panel) {
  const size_t panels = (n + panel - 1) / panel;
  std::vector<float> out(panels * panel * k, 0.0f);
  for (size_t j = 0; j < n; ++j) {
    for (size_t p = 0; p < k; ++p) out[(j / panel) * panel * k + p * panel + j % panel] = w[j * k + p];
  }
  return out;
}

BlobSpec MakeValidPanelSpec(const sharp::ModelConfig& config, uint32_t seed, uint32_t panel) {
  BlobSpec spec = MakeValidSpec(config, seed);
  spec.magic = {'S', 'H', 'A', 'R', 'P', 'W', 'P', '\0'};
  spec.reserved = {};
  WriteLe(spec.reserved.data(), panel, 4);
  spec.layout_hash = LayoutHash(config, panel);
  for (TensorEntrySpec& t : spec.tensors) {
    const int i = FindTableIndex(t.name);
    if (i < 0 || !kTensorTable[i].gemm) continue;
    uint32_t rest = 1;
    for (uint32_t d = 1; d < t.ndim; ++d) rest *= t.dims[d];
    t.values = PanelsOf(t.values, t.dims[0], rest, panel);
    t.dtype = sharp::blob::kDtypeF32Panels;
  }
  return spec;
}

AlignedBuffer Serialize(const BlobSpec& spec, size_t misalign) {
  const size_t config_count = spec.config.size();
  const size_t tensor_count = spec.tensors.size();
  const size_t table_offset = 128 + 64 * config_count;
  const size_t data_offset = AlignUp(table_offset + 128 * tensor_count);
  std::vector<size_t> placed(tensor_count);
  size_t cursor = data_offset;
  for (size_t i = 0; i < tensor_count; ++i) {
    placed[i] = AlignUp(cursor);
    cursor = placed[i] + 4 * spec.tensors[i].values.size();
  }
  const size_t data_size = AlignUp(cursor - data_offset);
  const size_t file_size = data_offset + data_size + 4;

  AlignedBuffer out(file_size, misalign);
  uint8_t* b = out.data();
  std::memcpy(b + bo::kMagic, spec.magic.data(), 8);
  WriteLe(b + bo::kVersion, spec.version, 4);
  WriteLe(b + bo::kEndianMarker, spec.endian_marker, 4);
  WriteLe(b + bo::kHeaderSize, spec.header_size, 4);
  WriteLe(b + bo::kAlignment, spec.alignment, 4);
  WriteLe(b + bo::kConfigCount, config_count, 4);
  WriteLe(b + bo::kTensorCount, tensor_count, 4);
  WriteLe(b + bo::kConfigOffset, 128, 8);
  WriteLe(b + bo::kTableOffset, table_offset, 8);
  WriteLe(b + bo::kDataOffset, data_offset, 8);
  WriteLe(b + bo::kDataSize, data_size, 8);
  WriteLe(b + bo::kFileSize, file_size, 8);
  WriteLe(b + bo::kLayoutHash, spec.layout_hash, 8);
  WriteString(b + bo::kProducer, spec.producer, 32);
  std::memcpy(b + bo::kReserved, spec.reserved.data(), 8);

  for (size_t i = 0; i < config_count; ++i) {
    const ConfigEntrySpec& c = spec.config[i];
    uint8_t* e = b + ConfigEntryOffset(i);
    WriteString(e + bo::kCfgKey, c.key, 32);
    WriteLe(e + bo::kCfgType, c.type, 4);
    WriteLe(e + bo::kCfgReserved, c.reserved, 4);
    std::memcpy(e + bo::kCfgValue, c.value.data(), 24);
  }
  for (size_t i = 0; i < tensor_count; ++i) {
    const TensorEntrySpec& t = spec.tensors[i];
    uint8_t* e = b + table_offset + 128 * i;
    WriteString(e + bo::kTenName, t.name, 80);
    WriteLe(e + bo::kTenDtype, t.dtype, 4);
    WriteLe(e + bo::kTenNdim, t.ndim, 4);
    for (size_t k = 0; k < 4; ++k) WriteLe(e + bo::kTenDims + 4 * k, t.dims[k], 4);
    WriteLe(e + bo::kTenOffset, t.offset.value_or(placed[i]), 8);
    WriteLe(e + bo::kTenNbytes, t.nbytes.value_or(4 * t.values.size()), 8);
    WriteLe(e + bo::kTenReserved, t.reserved, 8);
    for (size_t v = 0; v < t.values.size(); ++v) {
      uint32_t bits;
      std::memcpy(&bits, &t.values[v], 4);
      WriteLe(b + placed[i] + 4 * v, bits, 4);
    }
  }
  Reseal(&out);
  return out;
}

std::vector<uint8_t> ExpectedTensorBytes(const BlobSpec& spec) {
  std::vector<uint8_t> out;
  for (const TensorEntrySpec& t : spec.tensors) {
    for (float v : t.values) {
      uint32_t bits;
      std::memcpy(&bits, &v, 4);
      for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(bits >> (8 * i)));
    }
  }
  return out;
}

// ---- Byte-level edits ----------------------------------------------------------------
uint32_t GetU32(const AlignedBuffer& b, size_t offset) {
  return static_cast<uint32_t>(ReadLe(b.data() + offset, 4));
}
uint64_t GetU64(const AlignedBuffer& b, size_t offset) { return ReadLe(b.data() + offset, 8); }
void PutU32(AlignedBuffer* b, size_t offset, uint32_t v) { WriteLe(b->data() + offset, v, 4); }
void PutU64(AlignedBuffer* b, size_t offset, uint64_t v) { WriteLe(b->data() + offset, v, 8); }

size_t ConfigEntryOffset(size_t i) { return 128 + 64 * i; }
size_t TensorEntryOffset(const AlignedBuffer& b, size_t i) {
  return static_cast<size_t>(GetU64(b, bo::kTableOffset)) + 128 * i;
}

void RecomputeConfigHash(AlignedBuffer* b) {
  size_t n = GetU32(*b, bo::kConfigCount);
  n = std::min(n * 64, b->size() > 128 ? b->size() - 128 : 0);
  PutU64(b, bo::kConfigHash, sharp::blob::Fnv1a64(sharp::blob::kFnv1a64Offset, b->data() + 128, n));
}

void RecomputeCrc(AlignedBuffer* b) {
  if (b->size() < 4) return;
  PutU32(b, b->size() - 4, sharp::blob::Crc32(0, b->data(), b->size() - 4));
}

void Reseal(AlignedBuffer* b) {
  RecomputeConfigHash(b);
  RecomputeCrc(b);
}

}  // namespace sharp::testing
