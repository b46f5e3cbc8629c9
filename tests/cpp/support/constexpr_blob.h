// A valid weight blob computed at compile time, so that a test can place it
// in an `alignas(64) static const` array (constant-initialised, in .rodata:
// the flash-resident case) without a build step.
//
// Tensor data is all zeros: only the header, config entries and tensor
// table (the first data_offset bytes) are computed element by element; the
// CRC of the zero data that follows is obtained in O(log n) by multiplying
// the CRC register by x^(8n) modulo the CRC polynomial (zlib's
// crc32_combine), so the constexpr evaluation stays small.
//
//   constexpr size_t kSize = sharp::testing::ConstexprBlobSize(kConfig);
//   alignas(64) static const sharp::testing::ConstexprBlob<kSize> kBlob =
//       sharp::testing::MakeConstexprBlob<kSize>(kConfig);
//   LoadWeightBlob(kBlob.bytes, kSize, kConfig, &weights);
#pragma once

#include <cstddef>
#include <cstdint>

#include "sharp/blob/layout.generated.h"
#include "sharp/model_config.h"

namespace sharp::testing {

namespace constexpr_blob_detail {

using sharp::blob::DimSymbol;
using sharp::blob::TensorSpec;

constexpr uint32_t kPoly = 0xEDB88320u;

struct CrcTable {
  uint32_t t[256];
};
constexpr CrcTable MakeCrcTable() {
  CrcTable table{};
  for (uint32_t b = 0; b < 256; ++b) {
    uint32_t c = b;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ kPoly : (c >> 1);
    table.t[b] = c;
  }
  return table;
}
inline constexpr CrcTable kCrcTable = MakeCrcTable();

// a(x) * b(x) mod P(x), reflected (bit 31 is x^0): zlib's multmodp.
constexpr uint32_t MultModP(uint32_t a, uint32_t b) {
  uint32_t m = 1u << 31;
  uint32_t p = 0;
  for (;;) {
    if (a & m) {
      p ^= b;
      if ((a & (m - 1)) == 0) break;
    }
    m >>= 1;
    b = (b & 1u) ? (b >> 1) ^ kPoly : b >> 1;
  }
  return p;
}

// x^(8n) mod P(x).
constexpr uint32_t XPow8n(uint64_t n) {
  uint32_t result = 1u << 31;  // x^0
  uint32_t square = 1u << 30;  // x^1
  for (int i = 0; i < 3; ++i) square = MultModP(square, square);  // x^8
  while (n != 0) {
    if (n & 1u) result = MultModP(square, result);
    square = MultModP(square, square);
    n >>= 1;
  }
  return result;
}

// CRC-32 of (bytes whose CRC is `crc`) followed by n zero bytes.
constexpr uint32_t CrcExtendZeros(uint32_t crc, uint64_t n) {
  return MultModP(XPow8n(n), crc ^ 0xFFFFFFFFu) ^ 0xFFFFFFFFu;
}

constexpr uint32_t Crc(const uint8_t* p, size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) c = kCrcTable.t[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return ~c;
}

constexpr uint64_t Fnv(uint64_t h, uint8_t b) { return (h ^ b) * 0x100000001B3ull; }
constexpr uint64_t FnvString(uint64_t h, const char* s) {
  for (; *s != '\0'; ++s) h = Fnv(h, static_cast<uint8_t>(*s));
  return h;
}
constexpr uint64_t FnvDecimal(uint64_t h, uint64_t v) {
  char digits[20] = {};
  int n = 0;
  do {
    digits[n++] = static_cast<char>('0' + v % 10);
    v /= 10;
  } while (v != 0);
  while (n > 0) h = Fnv(h, static_cast<uint8_t>(digits[--n]));
  return h;
}

constexpr int64_t Symbol(DimSymbol s, const ModelConfig& c) {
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
  return 0;
}
constexpr uint64_t Dim(const TensorSpec& s, uint32_t k, const ModelConfig& c) {
  return static_cast<uint64_t>(Symbol(s.dims[k].symbol, c)) * s.dims[k].multiplier;
}
constexpr bool DepthOn(const TensorSpec& s, const ModelConfig& c) {
  switch (s.depth) {
    case sharp::blob::DepthKey::kNone: return true;
    case sharp::blob::DepthKey::kEncoder: return c.encoder_depth > s.layer;
    case sharp::blob::DepthKey::kDecoder: return c.decoder_depth > s.layer;
    case sharp::blob::DepthKey::kTarget: return c.target_depth > s.layer;
    case sharp::blob::DepthKey::kInteraction: return c.interaction_depth > s.layer;
  }
  return false;
}
constexpr bool Enabled(const TensorSpec& s, const ModelConfig& c) {
  if (!DepthOn(s, c)) return false;
  switch (s.feature) {
    case sharp::blob::Feature::kAlways: return true;
    case sharp::blob::Feature::kBiasedInteraction: return c.biased_interaction != 0;
    case sharp::blob::Feature::kMultiAgent: return c.multi_agent != 0;
  }
  return false;
}
constexpr uint64_t Bytes(const TensorSpec& s, const ModelConfig& c) {
  uint64_t n = 4;
  for (uint32_t k = 0; k < s.ndim; ++k) n *= Dim(s, k, c);
  return n;
}
constexpr size_t AlignUp(size_t v) { return (v + 63) / 64 * 64; }
constexpr bool StrEqual(const char* a, const char* b) {
  for (; *a != '\0' || *b != '\0'; ++a, ++b) {
    if (*a != *b) return false;
  }
  return true;
}

struct Layout {
  size_t tensor_count;
  size_t table_offset;
  size_t data_offset;
  size_t data_size;
  size_t file_size;
};

constexpr Layout ComputeLayout(const ModelConfig& c) {
  Layout l{};
  for (const TensorSpec& s : sharp::blob::kTensorTable) l.tensor_count += Enabled(s, c) ? 1 : 0;
  l.table_offset = 128 + 64 * sharp::blob::kConfigKeyCount;
  l.data_offset = AlignUp(l.table_offset + 128 * l.tensor_count);
  size_t cursor = l.data_offset;
  for (const TensorSpec& s : sharp::blob::kTensorTable) {
    if (Enabled(s, c)) cursor = AlignUp(cursor) + static_cast<size_t>(Bytes(s, c));
  }
  l.data_size = AlignUp(cursor - l.data_offset);
  l.file_size = l.data_offset + l.data_size + 4;
  return l;
}

constexpr void Put(uint8_t* p, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
constexpr void PutString(uint8_t* p, const char* s, size_t capacity) {
  for (size_t i = 0; i < capacity && s[i] != '\0'; ++i) p[i] = static_cast<uint8_t>(s[i]);
}
constexpr uint64_t Bits(double d) {
  // constexpr bit_cast is C++20; the test configs only use values exactly
  // representable with this decomposition (normal, finite).
  if (d == 0.0) return 0;
  uint64_t sign = 0;
  if (d < 0) {
    sign = 1ull << 63;
    d = -d;
  }
  int exponent = 0;
  while (d >= 2.0) {
    d /= 2.0;
    ++exponent;
  }
  while (d < 1.0) {
    d *= 2.0;
    --exponent;
  }
  // d in [1, 2): 52 fraction bits, exact (multiplying by 2 is exact).
  double frac = d - 1.0;
  uint64_t mantissa = 0;
  for (int i = 0; i < 52; ++i) {
    frac *= 2.0;
    mantissa <<= 1;
    if (frac >= 1.0) {
      mantissa |= 1;
      frac -= 1.0;
    }
  }
  return sign | (static_cast<uint64_t>(exponent + 1023) << 52) | mantissa;
}

}  // namespace constexpr_blob_detail

template <size_t N>
struct ConstexprBlob {
  alignas(64) uint8_t bytes[N];
};

constexpr size_t ConstexprBlobSize(const ModelConfig& config) {
  return constexpr_blob_detail::ComputeLayout(config).file_size;
}

template <size_t N>
constexpr ConstexprBlob<N> MakeConstexprBlob(const ModelConfig& c) {
  namespace d = constexpr_blob_detail;
  const d::Layout l = d::ComputeLayout(c);
  ConstexprBlob<N> blob{};
  if (l.file_size != N) return blob;  // wrong N: an invalid (all-zero) blob
  uint8_t* b = blob.bytes;
  const char magic[8] = {'S', 'H', 'A', 'R', 'P', 'W', 'B', '\0'};
  for (int i = 0; i < 8; ++i) b[i] = static_cast<uint8_t>(magic[i]);
  d::Put(b + 8, sharp::blob::kFormatVersion, 4);
  d::Put(b + 12, sharp::blob::kEndianMarker, 4);
  d::Put(b + 16, 128, 4);
  d::Put(b + 20, 64, 4);
  d::Put(b + 24, sharp::blob::kConfigKeyCount, 4);
  d::Put(b + 28, l.tensor_count, 4);
  d::Put(b + 32, 128, 8);
  d::Put(b + 40, l.table_offset, 8);
  d::Put(b + 48, l.data_offset, 8);
  d::Put(b + 56, l.data_size, 8);
  d::Put(b + 64, l.file_size, 8);
  d::PutString(b + 88, "sharp-test constexpr", 32);

  // Config entries, in kConfigKeys order.
  const int64_t ints[] = {0, c.embed_dim, c.num_heads, c.mlp_hidden, c.num_modes,
                          c.future_steps, c.history_steps, c.actor_types, c.hist_features,
                          c.pose_features, c.lane_points, c.encoder_depth, c.decoder_depth,
                          c.target_depth, c.interaction_depth, c.target_offset,
                          c.biased_interaction, c.multi_agent};
  uint64_t config_hash = 0xCBF29CE484222325ull;
  for (size_t i = 0; i < sharp::blob::kConfigKeyCount; ++i) {
    uint8_t* e = b + 128 + 64 * i;
    const auto& key = sharp::blob::kConfigKeys[i];
    d::PutString(e, key.name, 32);
    d::Put(e + 32, static_cast<uint32_t>(key.type), 4);
    if (key.type == sharp::blob::ConfigType::kString) {
      d::PutString(e + 40, c.preset, 23);
    } else if (key.type == sharp::blob::ConfigType::kFloat) {
      d::Put(e + 40, d::Bits(d::StrEqual(key.name, "frame_rate") ? c.frame_rate : c.radius), 8);
    } else {
      d::Put(e + 40, static_cast<uint64_t>(ints[i]), 8);
    }
    for (size_t k = 0; k < 64; ++k) config_hash = d::Fnv(config_hash, e[k]);
  }
  d::Put(b + 72, config_hash, 8);

  // Tensor table (data stays zero) and layout signature.
  uint64_t layout_hash = 0xCBF29CE484222325ull;
  size_t cursor = l.data_offset;
  size_t row = 0;
  for (const d::TensorSpec& s : sharp::blob::kTensorTable) {
    if (!d::Enabled(s, c)) continue;
    uint8_t* e = b + l.table_offset + 128 * row++;
    const size_t offset = d::AlignUp(cursor);
    const uint64_t nbytes = d::Bytes(s, c);
    d::PutString(e, s.name, 80);
    d::Put(e + 80, sharp::blob::kDtypeF32, 4);
    d::Put(e + 84, s.ndim, 4);
    layout_hash = d::FnvString(layout_hash, s.name);
    layout_hash = d::FnvString(layout_hash, ":f32:");
    for (uint32_t k = 0; k < s.ndim; ++k) {
      d::Put(e + 88 + 4 * k, d::Dim(s, k, c), 4);
      if (k > 0) layout_hash = d::Fnv(layout_hash, 'x');
      layout_hash = d::FnvDecimal(layout_hash, d::Dim(s, k, c));
    }
    layout_hash = d::Fnv(layout_hash, '\n');
    d::Put(e + 104, offset, 8);
    d::Put(e + 112, nbytes, 8);
    cursor = offset + static_cast<size_t>(nbytes);
  }
  d::Put(b + 80, layout_hash, 8);

  // CRC of everything before the trailer: the computed head, then zeros.
  const uint32_t crc = d::CrcExtendZeros(d::Crc(b, l.data_offset), l.data_size);
  d::Put(b + l.file_size - 4, crc, 4);
  return blob;
}

}  // namespace sharp::testing
