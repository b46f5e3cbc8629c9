#include "sharp/blob/blob_loader.h"

#include <cstring>
#include <limits>

#include "sharp/blob/crc32.h"

// Tensor data is handed out as `const float*` into the little-endian blob.
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__) && \
    __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "sharp-embedded reads float32 tensors in place: little-endian targets only"
#endif
static_assert(std::numeric_limits<float>::is_iec559 && sizeof(float) == 4, "IEEE float32 required");
static_assert(std::numeric_limits<double>::is_iec559 && sizeof(double) == 8, "IEEE float64 required");

namespace sharp {
namespace {

using blob::ConfigType;
using blob::DimExpr;
using blob::DimSymbol;
using blob::DepthKey;
using blob::Feature;
using blob::TensorSpec;

// ---- Byte layout (docs/blob_format.md) --------------------------------------
namespace hdr {
constexpr size_t kMagic = 0;
constexpr size_t kVersion = 8;
constexpr size_t kEndianMarker = 12;
constexpr size_t kHeaderSize = 16;
constexpr size_t kAlignment = 20;
constexpr size_t kConfigCount = 24;
constexpr size_t kTensorCount = 28;
constexpr size_t kConfigOffset = 32;
constexpr size_t kTableOffset = 40;
constexpr size_t kDataOffset = 48;
constexpr size_t kDataSize = 56;
constexpr size_t kFileSize = 64;
constexpr size_t kConfigHash = 72;
constexpr size_t kLayoutHash = 80;
constexpr size_t kProducer = 88;
constexpr size_t kReserved = 120;
constexpr size_t kReservedSize = 8;
static_assert(kProducer + blob::kProducerCapacity == kReserved, "header layout");
static_assert(kReserved + kReservedSize == blob::kHeaderSize, "header layout");
}  // namespace hdr

namespace cfg {
constexpr size_t kKey = 0;
constexpr size_t kType = 32;
constexpr size_t kReserved = 36;
constexpr size_t kValue = 40;
constexpr size_t kNumberSize = 8;  // int64 / float64 in the first 8 value bytes
static_assert(kKey + blob::kConfigKeyCapacity == kType, "config entry layout");
static_assert(kValue + blob::kConfigValueCapacity == blob::kConfigEntrySize, "config entry layout");
}  // namespace cfg

namespace ten {
constexpr size_t kName = 0;
constexpr size_t kDtype = 80;
constexpr size_t kNdim = 84;
constexpr size_t kDims = 88;
constexpr size_t kOffset = 104;
constexpr size_t kNbytes = 112;
constexpr size_t kReserved = 120;
static_assert(kName + blob::kTensorNameCapacity == kDtype, "tensor entry layout");
static_assert(kDims + 4 * blob::kMaxDims == kOffset, "tensor entry layout");
static_assert(kReserved + 8 == blob::kTensorEntrySize, "tensor entry layout");
}  // namespace ten

static_assert(sizeof(blob::kConfigKeys) / sizeof(blob::kConfigKeys[0]) == blob::kConfigKeyCount,
              "kConfigKeys / kConfigKeyCount");
static_assert(sizeof(blob::kTensorTable) / sizeof(blob::kTensorTable[0]) == blob::kTensorCount,
              "kTensorTable / kTensorCount");
static_assert(static_cast<size_t>(blob::TensorId::consitency_module_pi_4_bias) + 1 == blob::kTensorCount,
              "TensorId / kTensorCount");
static_assert(blob::kMaxTensors <= 0xFFFFu, "tensor indices fit 16 bits");

// ---- Little-endian decoding, byte by byte (no alignment or aliasing UB) ----
inline uint32_t LoadU32(const uint8_t* p) {
  return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
}
inline uint64_t LoadU64(const uint8_t* p) {
  return uint64_t{LoadU32(p)} | (uint64_t{LoadU32(p + 4)} << 32);
}
inline int64_t LoadI64(const uint8_t* p) {
  const uint64_t u = LoadU64(p);
  int64_t v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}
inline double LoadF64(const uint8_t* p) {
  const uint64_t u = LoadU64(p);
  double v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}
constexpr uint32_t ByteSwap32(uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0x0000FF00u) | ((v << 8) & 0x00FF0000u) | (v << 24);
}

bool AllZero(const uint8_t* p, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (p[i] != 0) return false;
  }
  return true;
}

// Index of the first NUL in [p, p + capacity), or `capacity` if there is none.
size_t BoundedLength(const uint8_t* p, size_t capacity) {
  for (size_t i = 0; i < capacity; ++i) {
    if (p[i] == 0) return i;
  }
  return capacity;
}

// A NUL-terminated field followed only by zero bytes.
bool IsPaddedString(const uint8_t* p, size_t capacity) {
  const size_t n = BoundedLength(p, capacity);
  return n < capacity && AllZero(p + n, capacity - n);
}

// `field` (NUL-terminated within its capacity, already validated) equals `text`.
bool FieldEquals(const uint8_t* field, size_t capacity, const char* text) {
  for (size_t i = 0; i < capacity; ++i) {
    if (field[i] != static_cast<uint8_t>(text[i])) return false;
    if (text[i] == '\0') return true;
  }
  return false;
}

constexpr uint64_t AlignUp(uint64_t v) {
  return (v + (blob::kAlignment - 1)) / blob::kAlignment * blob::kAlignment;
}

// a * b, false on uint64 overflow.
bool CheckedMul(uint64_t a, uint64_t b, uint64_t* out) {
  if (a != 0 && b > std::numeric_limits<uint64_t>::max() / a) return false;
  *out = a * b;
  return true;
}

// ---- The compiled configuration --------------------------------------------
// The blob's config keys, in order, and the ModelConfig field each maps to.
struct ConfigField {
  const char* name;
  ConfigType type;
  int64_t ModelConfig::*int_field;
  double ModelConfig::*float_field;
  const char* ModelConfig::*string_field;
};

constexpr ConfigField kConfigFields[] = {
    {"preset", ConfigType::kString, nullptr, nullptr, &ModelConfig::preset},
    {"embed_dim", ConfigType::kInt, &ModelConfig::embed_dim, nullptr, nullptr},
    {"num_heads", ConfigType::kInt, &ModelConfig::num_heads, nullptr, nullptr},
    {"mlp_hidden", ConfigType::kInt, &ModelConfig::mlp_hidden, nullptr, nullptr},
    {"num_modes", ConfigType::kInt, &ModelConfig::num_modes, nullptr, nullptr},
    {"future_steps", ConfigType::kInt, &ModelConfig::future_steps, nullptr, nullptr},
    {"history_steps", ConfigType::kInt, &ModelConfig::history_steps, nullptr, nullptr},
    {"actor_types", ConfigType::kInt, &ModelConfig::actor_types, nullptr, nullptr},
    {"hist_features", ConfigType::kInt, &ModelConfig::hist_features, nullptr, nullptr},
    {"pose_features", ConfigType::kInt, &ModelConfig::pose_features, nullptr, nullptr},
    {"lane_points", ConfigType::kInt, &ModelConfig::lane_points, nullptr, nullptr},
    {"encoder_depth", ConfigType::kInt, &ModelConfig::encoder_depth, nullptr, nullptr},
    {"decoder_depth", ConfigType::kInt, &ModelConfig::decoder_depth, nullptr, nullptr},
    {"target_depth", ConfigType::kInt, &ModelConfig::target_depth, nullptr, nullptr},
    {"interaction_depth", ConfigType::kInt, &ModelConfig::interaction_depth, nullptr, nullptr},
    {"target_offset", ConfigType::kInt, &ModelConfig::target_offset, nullptr, nullptr},
    {"biased_interaction", ConfigType::kInt, &ModelConfig::biased_interaction, nullptr, nullptr},
    {"multi_agent", ConfigType::kInt, &ModelConfig::multi_agent, nullptr, nullptr},
    {"frame_rate", ConfigType::kFloat, nullptr, &ModelConfig::frame_rate, nullptr},
    {"radius", ConfigType::kFloat, nullptr, &ModelConfig::radius, nullptr},
};

constexpr bool ConstexprStrEqual(const char* a, const char* b) {
  for (; *a != '\0' || *b != '\0'; ++a, ++b) {
    if (*a != *b) return false;
  }
  return true;
}

constexpr bool ConfigFieldsMatchGeneratedKeys() {
  if (sizeof(kConfigFields) / sizeof(kConfigFields[0]) != blob::kConfigKeyCount) return false;
  for (size_t i = 0; i < blob::kConfigKeyCount; ++i) {
    if (!ConstexprStrEqual(kConfigFields[i].name, blob::kConfigKeys[i].name)) return false;
    if (kConfigFields[i].type != blob::kConfigKeys[i].type) return false;
  }
  return true;
}
static_assert(ConfigFieldsMatchGeneratedKeys(),
              "layout.generated.h's config keys changed: update kConfigFields (and ModelConfig)");

constexpr size_t kSymbolCount = 8;
static_assert(static_cast<size_t>(DimSymbol::kPoseFeatures) + 1 == kSymbolCount, "DimSymbol");

bool FeatureEnabled(Feature feature, const ModelConfig& config) {
  switch (feature) {
    case Feature::kAlways:
      return true;
    case Feature::kBiasedInteraction:
      return config.biased_interaction != 0;
    case Feature::kMultiAgent:
      return config.multi_agent != 0;
  }
  return false;  // an enumerator this loader does not know: treat as off  GCOVR_EXCL_LINE enum-exhaustive
}

// A block's tensors exist when the configuration's depth is above its layer
// (a shallower custom network uses the first blocks of the layout).
bool DepthEnabled(DepthKey key, uint8_t layer, const ModelConfig& config) {
  switch (key) {
    case DepthKey::kNone:
      return true;
    case DepthKey::kEncoder:
      return config.encoder_depth > layer;
    case DepthKey::kDecoder:
      return config.decoder_depth > layer;
    case DepthKey::kTarget:
      return config.target_depth > layer;
    case DepthKey::kInteraction:
      return config.interaction_depth > layer;
  }
  return false;  // GCOVR_EXCL_LINE enum-exhaustive
}

bool TensorEnabled(const TensorSpec& spec, const ModelConfig& config) {
  return FeatureEnabled(spec.feature, config) && DepthEnabled(spec.depth, spec.layer, config);
}

// Checks that the generated table can describe `config` and fills the size of
// each dimension symbol. Every resolved dimension then fits uint32 and every
// tensor's byte count fits uint64.
Status ResolveSymbols(const ModelConfig& config, uint32_t symbols[kSymbolCount]) {
  if (config.preset == nullptr) return Status::kInvalidArgument;
  if (config.encoder_depth < 1 || config.encoder_depth > blob::kArchEncoderDepth ||
      config.decoder_depth < 1 || config.decoder_depth > blob::kArchDecoderDepth ||
      config.target_depth < 1 || config.target_depth > blob::kArchTargetDepth ||
      config.interaction_depth < 1 || config.interaction_depth > blob::kArchInteractionDepth) {
    return Status::kInvalidArgument;
  }
  const int64_t values[kSymbolCount] = {
      1,
      config.embed_dim,
      config.num_modes,
      config.future_steps,
      config.mlp_hidden,
      config.actor_types,
      config.hist_features,
      config.pose_features,
  };
  static_assert(static_cast<size_t>(DimSymbol::kOne) == 0 &&
                    static_cast<size_t>(DimSymbol::kEmbedDim) == 1 &&
                    static_cast<size_t>(DimSymbol::kNumModes) == 2 &&
                    static_cast<size_t>(DimSymbol::kFutureSteps) == 3 &&
                    static_cast<size_t>(DimSymbol::kMlpHidden) == 4 &&
                    static_cast<size_t>(DimSymbol::kActorTypes) == 5 &&
                    static_cast<size_t>(DimSymbol::kHistFeatures) == 6 &&
                    static_cast<size_t>(DimSymbol::kPoseFeatures) == 7,
                "DimSymbol order");
  for (size_t s = 0; s < kSymbolCount; ++s) {
    if (values[s] < 1 || values[s] > int64_t{std::numeric_limits<uint32_t>::max()}) {
      return Status::kInvalidArgument;
    }
    symbols[s] = static_cast<uint32_t>(values[s]);
  }
  for (const TensorSpec& spec : blob::kTensorTable) {
    if (spec.ndim > blob::kMaxDims) return Status::kInvalidArgument;
    uint64_t bytes = 4;
    for (uint32_t k = 0; k < spec.ndim; ++k) {
      const size_t s = static_cast<size_t>(spec.dims[k].symbol);
      if (s >= kSymbolCount) return Status::kInvalidArgument;
      uint64_t dim = 0;
      if (!CheckedMul(symbols[s], spec.dims[k].multiplier, &dim) ||
          dim > std::numeric_limits<uint32_t>::max() || !CheckedMul(bytes, dim, &bytes)) {
        return Status::kInvalidArgument;
      }
    }
  }
  return Status::kOk;
}

// Valid only after ResolveSymbols succeeded (fits uint32).
uint32_t ResolveDim(const DimExpr& d, const uint32_t symbols[kSymbolCount]) {
  return symbols[static_cast<size_t>(d.symbol)] * d.multiplier;
}

// The signature's type field: "f32", or "p<width>" for a GEMM weight of the panel form.
uint64_t LayoutHash(const ModelConfig& config, const uint32_t symbols[kSymbolCount], uint32_t panel) {
  blob::Fnv1a64Accumulator h;
  for (const TensorSpec& spec : blob::kTensorTable) {
    if (!TensorEnabled(spec, config)) continue;
    h.UpdateCString(spec.name);
    if (panel != 0 && spec.gemm) {
      h.UpdateCString(":p");
      h.UpdateDecimal(panel);
      h.UpdateByte(':');
    } else {
      h.UpdateCString(":f32:");
    }
    for (uint32_t k = 0; k < spec.ndim; ++k) {
      if (k > 0) h.UpdateByte('x');
      h.UpdateDecimal(ResolveDim(spec.dims[k], symbols));
    }
    h.UpdateByte('\n');
  }
  return h.value();
}

// Index in kTensorTable of the entry's name (validated NUL-terminated), or
// kTensorCount. `hint` is where the search starts (the blob is normally in
// table order, so this is one comparison per entry).
size_t FindTensor(const uint8_t* name, size_t hint) {
  for (size_t n = 0; n < blob::kTensorCount; ++n) {
    const size_t i = (hint + n) % blob::kTensorCount;
    if (FieldEquals(name, blob::kTensorNameCapacity, blob::kTensorTable[i].name)) return i;
  }
  return blob::kTensorCount;
}

// ---- The container (shared by LoadWeightBlob and InspectWeightBlob) -------
Status CheckConfigEntryStructure(const uint8_t* e) {
  if (!IsPaddedString(e + cfg::kKey, blob::kConfigKeyCapacity)) return Status::kBlobBadHeader;
  if (LoadU32(e + cfg::kReserved) != 0) return Status::kBlobBadHeader;
  const uint32_t type = LoadU32(e + cfg::kType);
  if (type == static_cast<uint32_t>(ConfigType::kInt) ||
      type == static_cast<uint32_t>(ConfigType::kFloat)) {
    if (!AllZero(e + cfg::kValue + cfg::kNumberSize,
                 blob::kConfigValueCapacity - cfg::kNumberSize)) {
      return Status::kBlobBadHeader;
    }
  } else if (type == static_cast<uint32_t>(ConfigType::kString)) {
    if (!IsPaddedString(e + cfg::kValue, blob::kConfigValueCapacity)) return Status::kBlobBadHeader;
  }
  // Any other type is "another type than compiled": kBlobConfigMismatch later.
  return Status::kOk;
}

// Magic, byte order and version, first: a file of another kind, order or
// format version is named as such rather than as damaged. *panel_form: the
// magic is the panel form's.
Status CheckIdentity(const uint8_t* b, bool* panel_form) {
  *panel_form = std::memcmp(b + hdr::kMagic, blob::kPanelMagic, sizeof blob::kPanelMagic) == 0;
  if (!*panel_form && std::memcmp(b + hdr::kMagic, blob::kMagic, sizeof blob::kMagic) != 0) {
    return Status::kBlobBadMagic;
  }
  const uint32_t marker = LoadU32(b + hdr::kEndianMarker);
  if (marker == ByteSwap32(blob::kEndianMarker)) return Status::kBlobWrongEndianness;
  if (marker != blob::kEndianMarker) return Status::kBlobBadHeader;
  if (LoadU32(b + hdr::kVersion) != blob::kFormatVersion) return Status::kBlobUnsupportedVersion;
  return Status::kOk;
}

// The header's own consistency: sizes, counts, section offsets, the reserved
// bytes (the panel form's first four hold its panel width, not 0). Fills the
// layout fields of `info`.
Status CheckHeaderFields(const uint8_t* b, bool panel_form, BlobHeaderInfo* info) {
  if (LoadU32(b + hdr::kHeaderSize) != blob::kHeaderSize) return Status::kBlobBadHeader;
  if (LoadU32(b + hdr::kAlignment) != blob::kAlignment) return Status::kBlobBadHeader;
  const uint32_t config_count = LoadU32(b + hdr::kConfigCount);
  const uint32_t tensor_count = LoadU32(b + hdr::kTensorCount);
  if (config_count > blob::kMaxConfigEntries || tensor_count > blob::kMaxTensors) {
    return Status::kBlobBadHeader;
  }
  // Bounded by the counts: none of these can overflow.
  const uint64_t config_offset = blob::kHeaderSize;
  // cppcheck-suppress redundantAssignment ; a false positive: a const initialisation, no earlier value
  const uint64_t table_offset = config_offset + uint64_t{blob::kConfigEntrySize} * config_count;
  // cppcheck-suppress redundantAssignment ; a false positive: a const initialisation, no earlier value
  const uint64_t table_end = table_offset + uint64_t{blob::kTensorEntrySize} * tensor_count;
  if (LoadU64(b + hdr::kConfigOffset) != config_offset) return Status::kBlobBadHeader;
  if (LoadU64(b + hdr::kTableOffset) != table_offset) return Status::kBlobBadHeader;
  const uint64_t data_offset = LoadU64(b + hdr::kDataOffset);
  if (data_offset != AlignUp(table_end)) return Status::kBlobBadHeader;
  const uint64_t data_size = LoadU64(b + hdr::kDataSize);
  if (data_size % blob::kAlignment != 0) return Status::kBlobBadHeader;
  // file_size == data_offset + data_size + 4, without overflow.
  const uint64_t file_size = LoadU64(b + hdr::kFileSize);
  if (file_size < data_offset + 4 || file_size - data_offset - 4 != data_size) {
    return Status::kBlobBadHeader;
  }
  const uint32_t panel = panel_form ? LoadU32(b + hdr::kReserved) : 0;
  const size_t zero_from = panel_form ? 4 : 0;
  if ((panel_form && panel == 0) || !AllZero(b + hdr::kReserved + zero_from, hdr::kReservedSize - zero_from)) {
    return Status::kBlobBadHeader;
  }
  info->config_count = config_count;
  info->tensor_count = tensor_count;
  info->panel = panel;
  info->table_offset = table_offset;
  info->data_offset = data_offset;
  info->data_size = data_size;
  info->file_size = file_size;
  return Status::kOk;
}

// Config hash and the structure of every config entry.
Status CheckConfigEntries(const uint8_t* b, uint32_t config_count, uint64_t config_hash) {
  const uint8_t* entries = b + blob::kHeaderSize;
  const size_t config_bytes = size_t{blob::kConfigEntrySize} * config_count;
  if (blob::Fnv1a64(blob::kFnv1a64Offset, entries, config_bytes) != config_hash) {
    return Status::kBlobBadHeader;
  }
  for (uint32_t i = 0; i < config_count; ++i) {
    const Status s = CheckConfigEntryStructure(entries + size_t{blob::kConfigEntrySize} * i);
    if (s != Status::kOk) return s;
  }
  return Status::kOk;
}

// Checks from "blob base not 64-byte aligned" to "config_hash / key not
// NUL-terminated" (data is not null). Fills `info` on success.
Status ValidateContainer(const void* data, size_t size, BlobHeaderInfo* info) {
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the address's alignment is the check
  if (reinterpret_cast<uintptr_t>(data) % blob::kAlignment != 0) return Status::kBlobMisaligned;
  if (size < blob::kHeaderSize) return Status::kBlobTruncated;
  const uint8_t* b = static_cast<const uint8_t*>(data);
  bool panel_form = false;
  Status s = CheckIdentity(b, &panel_form);
  if (s != Status::kOk) return s;
  BlobHeaderInfo h{};
  s = CheckHeaderFields(b, panel_form, &h);
  if (s != Status::kOk) return s;
  if (static_cast<uint64_t>(size) < h.file_size) return Status::kBlobTruncated;
  // Exactly file_size: bytes after the trailer are covered by no CRC, so a
  // blob glued to something else (or a size taken from the wrong symbol or
  // region) is refused instead of loading as if nothing were wrong.
  if (static_cast<uint64_t>(size) > h.file_size) return Status::kBlobTrailingBytes;
  // From here on file_size == size: every offset below file_size is addressable.

  const size_t crc_offset = static_cast<size_t>(h.file_size - 4);
  h.crc32 = LoadU32(b + crc_offset);
  if (blob::Crc32(0, b, crc_offset) != h.crc32) return Status::kBlobCrcMismatch;
  // Panels of another width would be misread by this build's GEMMs.
  if (panel_form && h.panel != blob::kPanelWidth) return Status::kPackPanelMismatch;
  h.config_hash = LoadU64(b + hdr::kConfigHash);
  s = CheckConfigEntries(b, h.config_count, h.config_hash);
  if (s != Status::kOk) return s;

  h.version = blob::kFormatVersion;
  h.layout_hash = LoadU64(b + hdr::kLayoutHash);
  std::memcpy(h.producer, b + hdr::kProducer, blob::kProducerCapacity);
  h.producer[blob::kProducerCapacity] = '\0';
  *info = h;
  return Status::kOk;
}

// ---- The configuration entries against the compiled ModelConfig -----------
bool ConfigValueMatches(const uint8_t* e, const ConfigField& field, const ModelConfig& config) {
  const uint8_t* v = e + cfg::kValue;
  switch (field.type) {
    case ConfigType::kInt:
      return LoadI64(v) == config.*(field.int_field);
    case ConfigType::kFloat: {
      // Exactly: the same float64 bit pattern.
      const double want = config.*(field.float_field);
      uint64_t want_bits;
      std::memcpy(&want_bits, &want, sizeof want_bits);
      return LoadU64(v) == want_bits;
    }
    case ConfigType::kString: {
      const char* want = config.*(field.string_field);
      return want != nullptr && FieldEquals(v, blob::kConfigValueCapacity, want);
    }
  }
  return false;
}

// The variant (single- or multi-agent) is compared before everything else in
// the configuration: an engine of the other variant is a deployment mistake
// worth its own status, not "some key differs". The first integer
// `multi_agent` entry decides; a missing or mistyped one is left to the full
// comparison (kBlobConfigMismatch).
bool VariantDiffers(const uint8_t* b, const BlobHeaderInfo& info, const ModelConfig& config) {
  for (uint32_t i = 0; i < info.config_count; ++i) {
    const uint8_t* e = b + blob::kHeaderSize + size_t{blob::kConfigEntrySize} * i;
    if (!FieldEquals(e + cfg::kKey, blob::kConfigKeyCapacity, "multi_agent")) continue;
    if (LoadU32(e + cfg::kType) != static_cast<uint32_t>(ConfigType::kInt)) continue;
    return (LoadI64(e + cfg::kValue) != 0) != (config.multi_agent != 0);
  }
  return false;
}

// Integer keys that are sizes of the network or of its input windows (D, K,
// T_f, T_h, depths, ...; layout.py SIZE_KEYS): a blob for another size set is
// named kBlobSizeMismatch (an AV1 blob given to an AV2 engine, a custom
// D = 64 blob to a D = 128 one), after the variant and before any other
// difference. Entries of another type are left to the full comparison.
bool IsSizeKey(size_t key) {
  const char* name = kConfigFields[key].name;
  return kConfigFields[key].type == ConfigType::kInt && !ConstexprStrEqual(name, "biased_interaction") &&
         !ConstexprStrEqual(name, "multi_agent");
}

bool SizesDiffer(const uint8_t* b, const BlobHeaderInfo& info, const ModelConfig& config) {
  for (uint32_t i = 0; i < info.config_count; ++i) {
    const uint8_t* e = b + blob::kHeaderSize + size_t{blob::kConfigEntrySize} * i;
    for (size_t k = 0; k < blob::kConfigKeyCount; ++k) {
      if (!IsSizeKey(k) || !FieldEquals(e + cfg::kKey, blob::kConfigKeyCapacity, kConfigFields[k].name)) continue;
      if (LoadU32(e + cfg::kType) != static_cast<uint32_t>(ConfigType::kInt)) break;
      if (LoadI64(e + cfg::kValue) != config.*(kConfigFields[k].int_field)) return true;
      break;
    }
  }
  return false;
}

Status CheckConfigAgainstCompiled(const uint8_t* b, const BlobHeaderInfo& info,
                                  const ModelConfig& config) {
  if (VariantDiffers(b, info, config)) return Status::kBlobVariantMismatch;
  if (SizesDiffer(b, info, config)) return Status::kBlobSizeMismatch;
  bool seen[blob::kConfigKeyCount] = {};
  for (uint32_t i = 0; i < info.config_count; ++i) {
    const uint8_t* e = b + blob::kHeaderSize + size_t{blob::kConfigEntrySize} * i;
    size_t key = blob::kConfigKeyCount;
    for (size_t k = 0; k < blob::kConfigKeyCount; ++k) {
      if (FieldEquals(e + cfg::kKey, blob::kConfigKeyCapacity, kConfigFields[k].name)) {
        key = k;
        break;
      }
    }
    if (key == blob::kConfigKeyCount) return Status::kBlobConfigMismatch;  // unknown key
    if (seen[key]) return Status::kBlobConfigMismatch;                      // given twice
    seen[key] = true;
    if (LoadU32(e + cfg::kType) != static_cast<uint32_t>(kConfigFields[key].type)) {
      return Status::kBlobConfigMismatch;
    }
    if (!ConfigValueMatches(e, kConfigFields[key], config)) return Status::kBlobConfigMismatch;
  }
  for (bool s : seen) {
    if (!s) return Status::kBlobConfigMismatch;  // a compiled key absent
  }
  return Status::kOk;
}

// ---- Tensor entries ---------------------------------------------------------
struct EntryFields {
  uint32_t dtype;
  uint32_t ndim;
  uint32_t dims[blob::kMaxDims];
  uint64_t offset;
  uint64_t nbytes;
};

EntryFields DecodeEntry(const uint8_t* e) {
  EntryFields f{};
  f.dtype = LoadU32(e + ten::kDtype);
  f.ndim = LoadU32(e + ten::kNdim);
  for (uint32_t k = 0; k < blob::kMaxDims; ++k) f.dims[k] = LoadU32(e + ten::kDims + 4 * k);
  f.offset = LoadU64(e + ten::kOffset);
  f.nbytes = LoadU64(e + ten::kNbytes);
  return f;
}

// Bytes of a tensor's data: 4 x product(dims), or for a panel entry of the
// panel form (width `panel`) the panels of [dims[0] x rest], dims[0] rounded up
// to the width. False on uint64 overflow or a panel entry of fewer than 2 dims.
bool StoredBytes(const EntryFields& f, uint32_t panel, uint64_t* bytes) {
  const bool panels = panel != 0 && f.dtype == blob::kDtypeF32Panels;
  if (panels && f.ndim < 2) return false;
  *bytes = 4;
  for (uint32_t k = 0; k < f.ndim; ++k) {
    // cppcheck-suppress redundantAssignment ; a false positive: a const initialisation, no earlier value
    const uint64_t dim = panels && k == 0 ? (uint64_t{f.dims[0]} + panel - 1) / panel * panel : f.dims[k];
    if (!CheckedMul(*bytes, dim, bytes)) return false;
  }
  return true;
}

// "tensor name not NUL-terminated, ndim > 4, nbytes != the data's size",
// plus the doc's "NUL padded", "unused dims 0" and "reserved 0".
bool EntryWellFormed(const uint8_t* e, uint32_t panel) {
  if (!IsPaddedString(e + ten::kName, blob::kTensorNameCapacity)) return false;
  const EntryFields f = DecodeEntry(e);
  if (f.ndim > blob::kMaxDims) return false;
  for (uint32_t k = f.ndim; k < blob::kMaxDims; ++k) {
    if (f.dims[k] != 0) return false;
  }
  uint64_t bytes = 0;
  if (!StoredBytes(f, panel, &bytes) || f.nbytes != bytes) return false;
  return LoadU64(e + ten::kReserved) == 0;
}

// The dtype the compiled table expects: panels for a GEMM weight of the panel form.
uint32_t ExpectedDtype(const TensorSpec& spec, uint32_t panel) {
  return panel != 0 && spec.gemm ? blob::kDtypeF32Panels : blob::kDtypeF32;
}

}  // namespace

// ---- BlobView ----------------------------------------------------------------
void BlobView::Reset() {
  base_ = nullptr;
  header_ = BlobHeaderInfo{};
}

Status BlobView::ConfigEntry(uint32_t index, BlobConfigEntryInfo* out) const {
  if (out == nullptr || base_ == nullptr || index >= header_.config_count) {
    return Status::kInvalidArgument;
  }
  const uint8_t* e = base_ + blob::kHeaderSize + size_t{blob::kConfigEntrySize} * index;
  *out = BlobConfigEntryInfo{};
  std::memcpy(out->key, e + cfg::kKey, blob::kConfigKeyCapacity);  // NUL-terminated: validated
  out->type = LoadU32(e + cfg::kType);
  if (out->type == static_cast<uint32_t>(ConfigType::kInt)) {
    out->int_value = LoadI64(e + cfg::kValue);
  } else if (out->type == static_cast<uint32_t>(ConfigType::kFloat)) {
    out->float_value = LoadF64(e + cfg::kValue);
  } else if (out->type == static_cast<uint32_t>(ConfigType::kString)) {
    std::memcpy(out->string_value, e + cfg::kValue, blob::kConfigValueCapacity);  // validated
  }
  return Status::kOk;
}

Status BlobView::TensorEntry(uint32_t index, BlobTensorEntryInfo* out) const {
  if (out == nullptr || base_ == nullptr || index >= header_.tensor_count) {
    return Status::kInvalidArgument;
  }
  const uint8_t* e =
      base_ + static_cast<size_t>(header_.table_offset) + size_t{blob::kTensorEntrySize} * index;
  *out = BlobTensorEntryInfo{};
  std::memcpy(out->name, e + ten::kName, blob::kTensorNameCapacity);
  out->name[blob::kTensorNameCapacity] = '\0';
  const EntryFields f = DecodeEntry(e);
  out->dtype = f.dtype;
  out->ndim = f.ndim;
  for (uint32_t k = 0; k < blob::kMaxDims; ++k) out->dims[k] = f.dims[k];
  out->offset = f.offset;
  out->nbytes = f.nbytes;
  return EntryWellFormed(e, header_.panel) ? Status::kOk : Status::kBlobBadTensorEntry;
}

Status InspectWeightBlob(const void* data, size_t size, BlobView* out) {
  if (data == nullptr || out == nullptr) return Status::kInvalidArgument;
  out->Reset();
  BlobHeaderInfo info{};
  const Status s = ValidateContainer(data, size, &info);
  if (s != Status::kOk) return s;
  out->base_ = static_cast<const uint8_t*>(data);
  out->header_ = info;
  return Status::kOk;
}

// ---- WeightBlob ----------------------------------------------------------------
void WeightBlob::Reset() {
  base_ = nullptr;
  header_ = BlobHeaderInfo{};
  for (uint32_t& s : symbols_) s = 0;
  for (const float*& p : ptrs_) p = nullptr;
}

TensorShape WeightBlob::shape(blob::TensorId id) const {
  TensorShape shape{};
  const size_t i = static_cast<size_t>(id);
  if (Stored(id) == nullptr) return shape;
  const TensorSpec& spec = blob::kTensorTable[i];
  shape.ndim = spec.ndim;
  for (uint32_t k = 0; k < spec.ndim && k < blob::kMaxDims; ++k) {
    shape.dims[k] = ResolveDim(spec.dims[k], symbols_);
  }
  return shape;
}

namespace {

// The tensor table of a blob whose container passed: entry i, and the
// compiled-table index of each entry's name once MatchNames succeeded.
struct Table {
  const uint8_t* b;
  const BlobHeaderInfo& info;
  const uint8_t* entry(uint32_t i) const {
    // cppcheck-suppress CastIntegerToAddressAtReturn ; a false positive: pointer plus offset
    return b + static_cast<size_t>(info.table_offset) + size_t{blob::kTensorEntrySize} * i;
  }
  // Index in kTensorTable of entry i; `hint` follows table order (one comparison per entry).
  size_t Find(uint32_t i, size_t* hint) const {
    const size_t t = FindTensor(entry(i) + ten::kName, *hint);
    *hint = t + 1;
    return t;
  }
};

// Well-formed entries, aligned, in bounds and in increasing order.
Status CheckPlacement(const Table& t) {
  const uint32_t n = t.info.tensor_count;
  const uint64_t data_end = t.info.file_size - 4;  // exclusive; the CRC trailer follows
  for (uint32_t i = 0; i < n; ++i) {
    if (!EntryWellFormed(t.entry(i), t.info.panel)) return Status::kBlobBadTensorEntry;
  }
  for (uint32_t i = 0; i < n; ++i) {
    if (DecodeEntry(t.entry(i)).offset % blob::kAlignment != 0) return Status::kBlobMisalignedOffset;
  }
  for (uint32_t i = 0; i < n; ++i) {
    const EntryFields f = DecodeEntry(t.entry(i));
    if (f.offset < t.info.data_offset || f.offset > data_end || f.nbytes > data_end - f.offset) {
      return Status::kBlobOffsetOutOfBounds;
    }
  }
  for (uint32_t i = 1; i < n; ++i) {
    const EntryFields prev = DecodeEntry(t.entry(i - 1));
    // Both in bounds: the sum cannot overflow.
    if (DecodeEntry(t.entry(i)).offset < prev.offset + prev.nbytes) return Status::kBlobOffsetOverlap;
  }
  return Status::kOk;
}

// Every name compiled and switched on, none twice; fills ptrs (by table index).
Status MatchNames(const Table& t, const ModelConfig& config, const float* ptrs[]) {
  size_t hint = 0;
  for (uint32_t i = 0; i < t.info.tensor_count; ++i) {
    const size_t k = t.Find(i, &hint);
    if (k == blob::kTensorCount || !TensorEnabled(blob::kTensorTable[k], config)) {
      return Status::kBlobUnexpectedTensor;
    }
  }
  hint = 0;
  for (uint32_t i = 0; i < t.info.tensor_count; ++i) {
    const size_t k = t.Find(i, &hint);  // found: checked above
    if (ptrs[k] != nullptr) return Status::kBlobDuplicateTensor;
    // 64-byte aligned (base and offset are), in bounds: a valid float pointer.
    // cppcheck-suppress invalidPointerCast ; little-endian binary32 at 64-byte offsets (checked at load)
    // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): aligned little-endian floats (checked at load)
    ptrs[k] = reinterpret_cast<const float*>(t.b + static_cast<size_t>(DecodeEntry(t.entry(i)).offset));
  }
  return Status::kOk;
}

// Each entry's dtype (the form's) and then its shape against the compiled table.
Status CheckTypes(const Table& t, const uint32_t symbols[kSymbolCount]) {
  size_t hint = 0;
  for (uint32_t i = 0; i < t.info.tensor_count; ++i) {
    const TensorSpec& spec = blob::kTensorTable[t.Find(i, &hint)];
    if (DecodeEntry(t.entry(i)).dtype != ExpectedDtype(spec, t.info.panel)) return Status::kBlobTensorDtypeMismatch;
  }
  hint = 0;
  for (uint32_t i = 0; i < t.info.tensor_count; ++i) {
    const TensorSpec& spec = blob::kTensorTable[t.Find(i, &hint)];
    const EntryFields f = DecodeEntry(t.entry(i));
    if (f.ndim != spec.ndim) return Status::kBlobTensorShapeMismatch;
    for (uint32_t k = 0; k < spec.ndim; ++k) {
      if (f.dims[k] != ResolveDim(spec.dims[k], symbols)) return Status::kBlobTensorShapeMismatch;
    }
  }
  return Status::kOk;
}

// The tensor-table checks, in the documented order, each over all entries.
// Fills ptrs (by table index) along the way; the caller resets on failure.
Status CheckTensorTable(const uint8_t* b, const BlobHeaderInfo& info, const ModelConfig& config,
                        const uint32_t symbols[kSymbolCount], const float* ptrs[]) {
  const Table t{b, info};
  Status s = CheckPlacement(t);
  if (s == Status::kOk) s = MatchNames(t, config, ptrs);
  if (s == Status::kOk) s = CheckTypes(t, symbols);
  if (s != Status::kOk) return s;
  for (size_t k = 0; k < blob::kTensorCount; ++k) {
    if (TensorEnabled(blob::kTensorTable[k], config) && ptrs[k] == nullptr) return Status::kBlobTensorMissing;
  }
  if (LayoutHash(config, symbols, info.panel) != info.layout_hash) return Status::kBlobLayoutMismatch;
  return Status::kOk;
}

}  // namespace

Status LoadWeightBlob(const void* data, size_t size, const ModelConfig& config, WeightBlob* out) {
  if (data == nullptr || out == nullptr) return Status::kInvalidArgument;
  out->Reset();
  uint32_t symbols[kSymbolCount] = {};
  Status s = ResolveSymbols(config, symbols);
  if (s != Status::kOk) return s;

  BlobHeaderInfo info{};
  s = ValidateContainer(data, size, &info);
  if (s != Status::kOk) return s;
  const uint8_t* b = static_cast<const uint8_t*>(data);
  s = CheckConfigAgainstCompiled(b, info, config);
  if (s != Status::kOk) return s;
  s = CheckTensorTable(b, info, config, symbols, out->ptrs_);
  if (s != Status::kOk) {
    out->Reset();
    return s;
  }
  out->base_ = b;
  out->header_ = info;
  for (size_t i = 0; i < kSymbolCount; ++i) out->symbols_[i] = symbols[i];
  return Status::kOk;
}

}  // namespace sharp
