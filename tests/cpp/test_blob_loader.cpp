// The weight-blob loader (core/sharp/blob/blob_loader.h) against
// docs/blob_format.md: valid blobs load, every documented failure is
// reported with its own status (blobs broken by hand, each reaching exactly
// the check it targets), single-byte damage is always caught, nothing is
// allocated, flash-resident blobs load, and the Python writer's blobs hold
// exactly the tensors computed independently from the checkpoint.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

#include "sharp/blob/blob_loader.h"
#include "sharp/blob/crc32.h"
#include "sharp/blob/layout.generated.h"
#include "sharp/model_config.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"
#include "support/alloc_counter.h"
#include "support/blob_builder.h"
#include "support/constexpr_blob.h"

namespace {

using sharp::BlobView;
using sharp::InspectWeightBlob;
using sharp::LoadWeightBlob;
using sharp::ModelConfig;
using sharp::Status;
using sharp::StatusName;
using sharp::WeightBlob;
using sharp::blob::kTensorCount;
using sharp::blob::kTensorTable;
using sharp::blob::TensorId;
using sharp::testing::AlignedBuffer;
using sharp::testing::AllocationCounter;
using sharp::testing::BlobSpec;
using sharp::testing::ConfigEntrySpec;
using sharp::testing::GetU32;
using sharp::testing::GetU64;
using sharp::testing::PutU32;
using sharp::testing::PutU64;
using sharp::testing::RecomputeConfigHash;
using sharp::testing::RecomputeCrc;
using sharp::testing::Reseal;
using sharp::testing::Serialize;
namespace bo = sharp::testing::blob_offsets;

// The smallest configuration the generated table allows (the lane encoder's
// literal 128/256/512 widths still make the blob ~0.7 MB). Depths are the
// architecture's: the table is generated for them.
constexpr ModelConfig kTinyConfig = {"tiny", 8, 2, 16, 2, 2, 10, 3, 5, 6, 20,
                                     4,      3, 2, 2,  1, 1, 0, 0.1, 150.0};

// Statuses compare as names, so a failure says "kBlobBadHeader vs kBlobCrcMismatch".
std::string Name(Status s) { return StatusName(s); }
#define EXPECT_STATUS(expr, status) EXPECT_EQ(Name(expr), Name(status))
#define ASSERT_STATUS(expr, status) ASSERT_EQ(Name(expr), Name(status))

// Tensors of the generated table that `config` switches on.
size_t EnabledTensorCount(const ModelConfig& config) {
  size_t n = 0;
  for (size_t i = 0; i < kTensorCount; ++i) n += sharp::testing::TensorEnabled(i, config) ? 1 : 0;
  return n;
}

bool IsEmpty(const WeightBlob& w) {
  if (w.loaded() || w.data() != nullptr || w.file_size() != 0 || w.tensor_count() != 0) return false;
  for (size_t i = 0; i < kTensorCount; ++i) {
    if (w.tensor(static_cast<TensorId>(i)) != nullptr) return false;
  }
  return true;
}

// Every load in this file goes through here: it also checks that the loader
// allocated nothing and, on failure, left `out` empty.
Status Load(const uint8_t* data, size_t size, const ModelConfig& config, WeightBlob* out) {
  AllocationCounter counter;
  const Status s = LoadWeightBlob(data, size, config, out);
  EXPECT_EQ(counter.count(), 0u) << "LoadWeightBlob allocated (status " << Name(s) << ")";
  if (s != Status::kOk && out != nullptr) {
    EXPECT_TRUE(IsEmpty(*out)) << "failed load (" << Name(s) << ") left *out half-filled";
  }
  return s;
}
Status Load(const AlignedBuffer& b, const ModelConfig& config, WeightBlob* out = nullptr) {
  WeightBlob local;
  return Load(b.data(), b.size(), config, out != nullptr ? out : &local);
}

// Valid blobs, built once per process.
const BlobSpec& Av2Spec() {
  static const BlobSpec spec = sharp::testing::MakeValidSpec(sharp::kAv2ModelConfig, 1);
  return spec;
}
const AlignedBuffer& Av2Blob() {
  static const AlignedBuffer blob = Serialize(Av2Spec());
  return blob;
}
const BlobSpec& Av2UnbiasedSpec() {
  static const BlobSpec spec = sharp::testing::MakeValidSpec(sharp::kAv2UnbiasedModelConfig, 2);
  return spec;
}
const AlignedBuffer& Av2UnbiasedBlob() {
  static const AlignedBuffer blob = Serialize(Av2UnbiasedSpec());
  return blob;
}
const BlobSpec& TinySpec() {
  static const BlobSpec spec = sharp::testing::MakeValidSpec(kTinyConfig, 3);
  return spec;
}
const AlignedBuffer& TinyBlob() {
  static const AlignedBuffer blob = Serialize(TinySpec());
  return blob;
}

size_t TensorEntry(const AlignedBuffer& b, size_t i) {
  return sharp::testing::TensorEntryOffset(b, i);
}

// Checks a loaded blob against the spec it was built from: every compiled
// tensor present (or absent when its feature is off), inside the buffer,
// 64-byte aligned, with the resolved shape and the spec's values.
void ExpectMatchesSpec(const WeightBlob& w, const AlignedBuffer& b, const BlobSpec& spec,
                       const ModelConfig& config) {
  ASSERT_TRUE(w.loaded());
  EXPECT_EQ(w.data(), b.data());
  EXPECT_EQ(w.file_size(), b.size());
  EXPECT_EQ(w.tensor_count(), spec.tensors.size());
  EXPECT_EQ(w.config_count(), sharp::blob::kConfigKeyCount);
  EXPECT_STREQ(w.producer(), spec.producer.c_str());
  EXPECT_EQ(w.header().version, 1u);
  EXPECT_EQ(w.header().layout_hash, sharp::testing::LayoutHash(config));
  for (size_t i = 0; i < kTensorCount; ++i) {
    const TensorId id = static_cast<TensorId>(i);
    const float* p = w.tensor(id);
    SCOPED_TRACE(kTensorTable[i].name);
    if (!sharp::testing::TensorEnabled(i, config)) {
      EXPECT_EQ(p, nullptr);
      EXPECT_EQ(w.numel(id), 0u);
      EXPECT_EQ(w.shape(id).ndim, 0u);
      continue;
    }
    ASSERT_NE(p, nullptr);
    const auto* bytes = reinterpret_cast<const uint8_t*>(p);
    EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % 64, 0u);
    const std::vector<uint32_t> shape = sharp::testing::ResolvedShape(i, config);
    const sharp::TensorShape got = w.shape(id);
    ASSERT_EQ(got.ndim, shape.size());
    uint64_t numel = 1;
    for (size_t k = 0; k < shape.size(); ++k) {
      EXPECT_EQ(got.dims[k], shape[k]);
      numel *= shape[k];
    }
    EXPECT_EQ(w.numel(id), numel);
    EXPECT_GE(bytes, b.data() + GetU64(b, bo::kDataOffset));
    EXPECT_LE(bytes + 4 * numel, b.data() + b.size() - 4);
    const int e = spec.FindTensor(kTensorTable[i].name);
    ASSERT_GE(e, 0);
    ASSERT_EQ(spec.tensors[e].values.size(), numel);
    EXPECT_EQ(std::memcmp(p, spec.tensors[e].values.data(), 4 * numel), 0);
  }
}

// ---- Checksums ------------------------------------------------------------------
TEST(BlobChecksums, Crc32KnownValues) {
  EXPECT_EQ(sharp::blob::Crc32(0, nullptr, 0), 0u);
  EXPECT_EQ(sharp::blob::Crc32(0, "123456789", 9), 0xCBF43926u);
  EXPECT_EQ(sharp::blob::Crc32(0, "a", 1), 0xE8B7BE43u);
  const char* fox = "The quick brown fox jumps over the lazy dog";
  EXPECT_EQ(sharp::blob::Crc32(0, fox, std::strlen(fox)), 0x414FA339u);
}

TEST(BlobChecksums, Crc32IsIncrementalAndMatchesBytewiseReference) {
  std::vector<uint8_t> data(300);
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<uint8_t>(i * 131 + 7);
  auto reference = [](const uint8_t* p, size_t n) {
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; ++i) {
      c ^= p[i];
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
    }
    return ~c;
  };
  for (size_t start = 0; start < 9; ++start) {  // unaligned starts
    for (size_t n = 0; n + start <= data.size(); n += 7) {
      EXPECT_EQ(sharp::blob::Crc32(0, data.data() + start, n), reference(data.data() + start, n));
    }
  }
  for (size_t split = 0; split <= data.size(); ++split) {
    sharp::blob::Crc32Accumulator acc;
    acc.Update(data.data(), split);
    acc.Update(data.data() + split, data.size() - split);
    EXPECT_EQ(acc.value(), reference(data.data(), data.size()));
  }
}

TEST(BlobChecksums, Crc32ZeroExtensionOfTheConstexprBuilder) {
  std::vector<uint8_t> data(5000, 0);
  for (size_t i = 0; i < 100; ++i) data[i] = static_cast<uint8_t>(i + 1);
  const uint32_t head = sharp::blob::Crc32(0, data.data(), 100);
  for (size_t zeros : {0u, 1u, 7u, 64u, 1000u, 4900u}) {
    EXPECT_EQ(sharp::testing::constexpr_blob_detail::CrcExtendZeros(head, zeros),
              sharp::blob::Crc32(0, data.data(), 100 + zeros));
  }
}

TEST(BlobChecksums, Fnv1a64KnownValues) {
  using sharp::blob::Fnv1a64;
  using sharp::blob::kFnv1a64Offset;
  EXPECT_EQ(Fnv1a64(kFnv1a64Offset, "", 0), 0xCBF29CE484222325ull);
  EXPECT_EQ(Fnv1a64(kFnv1a64Offset, "a", 1), 0xAF63DC4C8601EC8Cull);
  EXPECT_EQ(Fnv1a64(kFnv1a64Offset, "foobar", 6), 0x85944171F73967E8ull);
  sharp::blob::Fnv1a64Accumulator acc;
  acc.UpdateCString("x:");
  acc.UpdateDecimal(0);
  acc.UpdateByte('/');
  acc.UpdateDecimal(18446744073709551615ull);
  acc.UpdateDecimal(1203);
  const std::string text = "x:0/184467440737095516151203";
  EXPECT_EQ(acc.value(), Fnv1a64(kFnv1a64Offset, text.data(), text.size()));
}

// ---- Valid blobs --------------------------------------------------------------------
TEST(BlobLoader, LoadsAv2Blob) {
  WeightBlob w;
  ASSERT_STATUS(Load(Av2Blob(), sharp::kAv2ModelConfig, &w), Status::kOk);
  ExpectMatchesSpec(w, Av2Blob(), Av2Spec(), sharp::kAv2ModelConfig);
  EXPECT_EQ(w.tensor_count(), EnabledTensorCount(sharp::kAv2ModelConfig));
  EXPECT_EQ(w.tensor_count(), 329u);  // the official 339 keys less 2 x 5 BatchNorm entries
  EXPECT_EQ(w.tensor(TensorId::decoder_new_mode_embed_weight), nullptr);
  EXPECT_EQ(w.tensor(TensorId::consitency_module_norm_weight), nullptr);
  EXPECT_NE(w.tensor(TensorId::scene_interact_inter_blocks_0_id_bias_logit), nullptr);
  EXPECT_EQ(w.numel(TensorId::scene_interact_inter_blocks_0_id_bias_logit), 1u);
  const sharp::TensorShape s = w.shape(TensorId::decoder_loc_2_weight);
  EXPECT_EQ(s.ndim, 2u);
  EXPECT_EQ(s.dims[0], 200u);
  EXPECT_EQ(s.dims[1], 256u);
}

TEST(BlobLoader, LoadsAv2UnbiasedBlob) {
  WeightBlob w;
  ASSERT_STATUS(Load(Av2UnbiasedBlob(), sharp::kAv2UnbiasedModelConfig, &w), Status::kOk);
  ExpectMatchesSpec(w, Av2UnbiasedBlob(), Av2UnbiasedSpec(), sharp::kAv2UnbiasedModelConfig);
  EXPECT_EQ(w.tensor_count(), EnabledTensorCount(sharp::kAv2ModelConfig) - 2);
  EXPECT_EQ(w.tensor(TensorId::scene_interact_inter_blocks_0_id_bias_logit), nullptr);
  EXPECT_EQ(w.tensor(TensorId::scene_interact_inter_blocks_1_id_bias_logit), nullptr);
}

TEST(BlobLoader, LoadsTinyConfigBlob) {
  WeightBlob w;
  ASSERT_STATUS(Load(TinyBlob(), kTinyConfig, &w), Status::kOk);
  ExpectMatchesSpec(w, TinyBlob(), TinySpec(), kTinyConfig);
}

TEST(BlobLoader, BiasedAndUnbiasedBlobsAreNotInterchangeable) {
  EXPECT_STATUS(Load(Av2Blob(), sharp::kAv2UnbiasedModelConfig), Status::kBlobConfigMismatch);
  EXPECT_STATUS(Load(Av2UnbiasedBlob(), sharp::kAv2ModelConfig), Status::kBlobConfigMismatch);
  EXPECT_STATUS(Load(TinyBlob(), sharp::kAv2ModelConfig), Status::kBlobSizeMismatch);
}

// The buffer must be exactly file_size bytes: bytes after the CRC trailer
// are checked by nothing, so a blob with something appended (two files glued
// together, the size of the flash region instead of the blob's) is refused.
TEST(BlobLoaderStatus, TrailingBytes) {
  const AlignedBuffer& valid = TinyBlob();
  const size_t file_size = valid.size();
  ASSERT_EQ(GetU64(valid, bo::kFileSize), file_size);
  for (size_t extra : {size_t{1}, size_t{3}, size_t{4}, size_t{63}, size_t{64}, size_t{65},
                       size_t{4096}, size_t{1} << 20}) {
    for (uint8_t fill : {uint8_t{0x00}, uint8_t{0xA5}}) {
      SCOPED_TRACE(::testing::Message() << extra << " bytes of 0x" << std::hex << int{fill});
      AlignedBuffer b = valid;
      b.Resize(file_size + extra);
      for (size_t i = file_size; i < b.size(); ++i) b[i] = fill;
      WeightBlob w;
      EXPECT_STATUS(Load(b, kTinyConfig, &w), Status::kBlobTrailingBytes);
      BlobView view;
      EXPECT_STATUS(InspectWeightBlob(b.data(), b.size(), &view), Status::kBlobTrailingBytes);
      EXPECT_FALSE(view.valid());
      // The same bytes with the exact length still load.
      ASSERT_STATUS(Load(b.data(), file_size, kTinyConfig, &w), Status::kOk);
      EXPECT_EQ(w.file_size(), file_size);
    }
  }
  // A blob followed by a second copy of itself (a valid blob as the "trailer").
  AlignedBuffer twice = valid;
  twice.Resize(2 * file_size);
  std::memcpy(twice.data() + file_size, valid.data(), file_size);
  EXPECT_STATUS(Load(twice, kTinyConfig), Status::kBlobTrailingBytes);
  // An AV2 blob (tens of MB) with one byte more.
  AlignedBuffer av2 = Av2Blob();
  av2.Resize(av2.size() + 1);
  EXPECT_STATUS(Load(av2, sharp::kAv2ModelConfig), Status::kBlobTrailingBytes);
  EXPECT_STATUS(Load(Av2Blob(), sharp::kAv2ModelConfig), Status::kOk);
}

// The tools and tests read blob files with platform::ReadFileAligned and pass
// its size(): that must be the file's length, not the 64-byte-rounded
// allocation (a blob's length is 4 more than a multiple of 64).
TEST(BlobLoader, FileReadGivesTheExactLength) {
  const AlignedBuffer& valid = TinyBlob();
  ASSERT_NE(valid.size() % 64, 0u);
  char path[] = "/tmp/sharp_blob_exact_XXXXXX";
  const int fd = mkstemp(path);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(write(fd, valid.data(), valid.size()), static_cast<ssize_t>(valid.size()));
  close(fd);
  sharp::platform::AlignedFile file;
  ASSERT_TRUE(sharp::platform::ReadFileAligned(path, &file));
  EXPECT_EQ(file.size(), valid.size());
  WeightBlob w;
  EXPECT_STATUS(Load(file.data(), file.size(), kTinyConfig, &w), Status::kOk);
  // One byte appended to the file: refused through the same path.
  std::FILE* f = std::fopen(path, "ab");
  ASSERT_NE(f, nullptr);
  std::fputc(0, f);
  std::fclose(f);
  ASSERT_TRUE(sharp::platform::ReadFileAligned(path, &file));
  EXPECT_EQ(file.size(), valid.size() + 1);
  EXPECT_STATUS(Load(file.data(), file.size(), kTinyConfig, &w), Status::kBlobTrailingBytes);
  std::remove(path);
}

TEST(BlobLoaderStatus, TrailingBytesComeAfterIdentityAndHeaderBeforeCrc) {
  // Identity and header consistency are checked first (a longer buffer of
  // another kind is named as such); the size before the CRC (a damaged blob
  // with bytes appended is named by its size).
  const AlignedBuffer& valid = TinyBlob();
  const size_t n = valid.size();
  auto longer = [n](AlignedBuffer b) {
    b.Resize(n + 64);
    return b;
  };
  AlignedBuffer b = valid;
  b[bo::kMagic] ^= 0x20;
  EXPECT_STATUS(Load(longer(b), kTinyConfig), Status::kBlobBadMagic);
  b = valid;
  PutU32(&b, bo::kEndianMarker, 0x0D0C0B0Au);
  EXPECT_STATUS(Load(longer(b), kTinyConfig), Status::kBlobWrongEndianness);
  b = valid;
  PutU32(&b, bo::kVersion, 2);
  EXPECT_STATUS(Load(longer(b), kTinyConfig), Status::kBlobUnsupportedVersion);
  b = valid;
  PutU64(&b, bo::kFileSize, GetU64(valid, bo::kFileSize) + 64);  // data_size not grown with it
  EXPECT_STATUS(Load(longer(b), kTinyConfig), Status::kBlobBadHeader);
  b = valid;
  b[n - 100] ^= 1;
  EXPECT_STATUS(Load(longer(b), kTinyConfig), Status::kBlobTrailingBytes);
  EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobCrcMismatch);
  // The size that counts is the declared one: the same 64 appended bytes
  // declared in the header (file_size and data_size grown, CRC redone over
  // them) make a blob of that size, which loads; cut to the old size it is
  // short.
  b = longer(valid);
  PutU64(&b, bo::kFileSize, GetU64(valid, bo::kFileSize) + 64);
  PutU64(&b, bo::kDataSize, GetU64(valid, bo::kDataSize) + 64);
  Reseal(&b);
  EXPECT_STATUS(Load(b, kTinyConfig), Status::kOk);
  WeightBlob w;
  EXPECT_STATUS(Load(b.data(), n, kTinyConfig, &w), Status::kBlobTruncated);
}

TEST(BlobLoader, ReorderedTableLoadsByName) {
  // The loader binds entries by name, so a table in another order (offsets
  // still increasing) gives the same tensors. (Documented in the report: the
  // doc says "stored in table order" but names no status for another order.)
  BlobSpec spec = TinySpec();
  std::swap(spec.tensors[0], spec.tensors[5]);
  std::swap(spec.tensors[10], spec.tensors[200]);
  const AlignedBuffer b = Serialize(spec);
  WeightBlob w;
  ASSERT_STATUS(Load(b, kTinyConfig, &w), Status::kOk);
  ExpectMatchesSpec(w, b, spec, kTinyConfig);
}

TEST(BlobLoader, ReorderedConfigEntriesLoad) {
  BlobSpec spec = TinySpec();
  std::swap(spec.config[0], spec.config[19]);
  std::swap(spec.config[3], spec.config[7]);
  EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kOk);
}

TEST(BlobLoader, FailedLoadEmptiesAPreviouslyLoadedBlob) {
  WeightBlob w;
  ASSERT_STATUS(Load(TinyBlob(), kTinyConfig, &w), Status::kOk);
  AlignedBuffer b = TinyBlob();
  b[b.size() - 100] ^= 1;
  EXPECT_STATUS(Load(b, kTinyConfig, &w), Status::kBlobCrcMismatch);
  EXPECT_TRUE(IsEmpty(w));
  // A failure late in the tensor checks, after pointers were being bound.
  ASSERT_STATUS(Load(TinyBlob(), kTinyConfig, &w), Status::kOk);
  b = TinyBlob();
  PutU64(&b, bo::kLayoutHash, GetU64(b, bo::kLayoutHash) + 1);
  Reseal(&b);
  EXPECT_STATUS(Load(b, kTinyConfig, &w), Status::kBlobLayoutMismatch);
  EXPECT_TRUE(IsEmpty(w));
}

TEST(BlobLoader, LoadsFromStaticConstArrayFlashStyle) {
  constexpr size_t kSize = sharp::testing::ConstexprBlobSize(kTinyConfig);
  alignas(64) static const sharp::testing::ConstexprBlob<kSize> kFlash =
      sharp::testing::MakeConstexprBlob<kSize>(kTinyConfig);
  static_assert(alignof(decltype(kFlash)) == 64, "flash blob alignment");
  WeightBlob w;
  ASSERT_STATUS(Load(kFlash.bytes, kSize, kTinyConfig, &w), Status::kOk);
  EXPECT_EQ(w.data(), kFlash.bytes);
  EXPECT_EQ(w.file_size(), kSize);
  for (size_t i = 0; i < kTensorCount; ++i) {
    const float* p = w.tensor(static_cast<TensorId>(i));
    if (!sharp::testing::TensorEnabled(i, kTinyConfig)) {
      EXPECT_EQ(p, nullptr) << kTensorTable[i].name;
      continue;
    }
    ASSERT_NE(p, nullptr) << kTensorTable[i].name;
    const auto* bytes = reinterpret_cast<const uint8_t*>(p);
    EXPECT_GT(bytes, kFlash.bytes);
    EXPECT_LE(bytes + 4 * w.numel(static_cast<TensorId>(i)), kFlash.bytes + kSize - 4);
    EXPECT_EQ(p[0], 0.0f);
  }
  // Computed at compile time independently of the run-time builder: same layout hash.
  EXPECT_EQ(GetU64(AlignedBuffer(kFlash.bytes, kSize), bo::kLayoutHash),
            sharp::testing::LayoutHash(kTinyConfig));
}

// A flash region larger than the blob in it: the integrator passes the
// blob's size (NAME_size of --emit-cpp), not the region's.
struct FlashRegion {
  sharp::testing::ConstexprBlob<sharp::testing::ConstexprBlobSize(kTinyConfig)> blob;
  uint8_t tail[64];
};
alignas(64) const FlashRegion kFlashRegion = {
    sharp::testing::MakeConstexprBlob<sharp::testing::ConstexprBlobSize(kTinyConfig)>(kTinyConfig),
    {0xFF}};

TEST(BlobLoader, StaticConstArrayLoadsOnlyWithItsExactSize) {
  constexpr size_t kSize = sharp::testing::ConstexprBlobSize(kTinyConfig);
  static_assert(sizeof(FlashRegion) >= kSize + 64, "blob, its alignment padding, the tail");
  static_assert(offsetof(FlashRegion, blob) == 0, "blob at the region's start");
  WeightBlob w;
  ASSERT_STATUS(Load(kFlashRegion.blob.bytes, kSize, kTinyConfig, &w), Status::kOk);
  EXPECT_EQ(w.file_size(), kSize);
  const auto* region = reinterpret_cast<const uint8_t*>(&kFlashRegion);
  EXPECT_STATUS(Load(region, sizeof(FlashRegion), kTinyConfig, &w), Status::kBlobTrailingBytes);
  EXPECT_STATUS(Load(region, kSize + 1, kTinyConfig, &w), Status::kBlobTrailingBytes);
  EXPECT_STATUS(Load(region, kSize - 1, kTinyConfig, &w), Status::kBlobTruncated);
}

// ---- The multi-agent variant ------------------------------------------------------
// MA blobs add decoder.new_mode_embed and the consitency_module.* tensors
// (Feature::kMultiAgent); an engine of the other variant refuses a blob with
// kBlobVariantMismatch, before any other configuration difference.
constexpr ModelConfig kTinyMaConfig = {"tiny", 8, 2, 16, 2, 2, 10, 3, 5, 6, 20,
                                       4,      3, 2, 2,  1, 1, 1, 0.1, 150.0};

const BlobSpec& Av2MaSpec() {
  static const BlobSpec spec = sharp::testing::MakeValidSpec(sharp::kAv2MaModelConfig, 4);
  return spec;
}
const AlignedBuffer& Av2MaBlob() {
  static const AlignedBuffer blob = Serialize(Av2MaSpec());
  return blob;
}
const BlobSpec& TinyMaSpec() {
  static const BlobSpec spec = sharp::testing::MakeValidSpec(kTinyMaConfig, 5);
  return spec;
}
const AlignedBuffer& TinyMaBlob() {
  static const AlignedBuffer blob = Serialize(TinyMaSpec());
  return blob;
}

bool IsMultiAgentTensor(size_t i) {
  return kTensorTable[i].feature == sharp::blob::Feature::kMultiAgent;
}

TEST(BlobLoaderVariant, TableHasTheOfficialMultiAgentTensors) {
  size_t ma = 0, consistency = 0;
  for (size_t i = 0; i < kTensorCount; ++i) {
    const std::string name = kTensorTable[i].name;
    const bool prefixed = name.rfind("consitency_module.", 0) == 0;
    EXPECT_EQ(IsMultiAgentTensor(i), prefixed || name == "decoder.new_mode_embed.weight") << name;
    ma += IsMultiAgentTensor(i) ? 1 : 0;
    consistency += prefixed ? 1 : 0;
  }
  // STATE_DICT_AV2_MA.txt: 431 = 339 SA keys + new_mode_embed + 91 consistency keys.
  EXPECT_EQ(consistency, 91u);
  EXPECT_EQ(ma, 92u);
  EXPECT_EQ(sharp::blob::kArchConsistencyDepth1, 3);
  EXPECT_EQ(sharp::blob::kArchConsistencyDepth2, 3);
  EXPECT_EQ(EnabledTensorCount(sharp::kAv2MaModelConfig), 329u + 92u);
  EXPECT_EQ(EnabledTensorCount(sharp::kAv2MaUnbiasedModelConfig), 327u + 92u);
}

TEST(BlobLoaderVariant, LoadsAv2MaBlob) {
  WeightBlob w;
  ASSERT_STATUS(Load(Av2MaBlob(), sharp::kAv2MaModelConfig, &w), Status::kOk);
  ExpectMatchesSpec(w, Av2MaBlob(), Av2MaSpec(), sharp::kAv2MaModelConfig);
  EXPECT_EQ(w.tensor_count(), 421u);
  uint64_t consistency = 0;
  for (size_t i = 0; i < kTensorCount; ++i) {
    if (std::string(kTensorTable[i].name).rfind("consitency_module.", 0) == 0) {
      consistency += w.numel(static_cast<TensorId>(i));
    }
  }
  EXPECT_EQ(consistency, 1365193u);  // MODEL_NOTES_MA: the consistency module's parameters
  const struct {
    TensorId id;
    uint32_t ndim, d0, d1;
  } shapes[] = {
      {TensorId::decoder_new_mode_embed_weight, 2, 6, 128},
      {TensorId::consitency_module_actor_type_embed, 2, 3, 128},
      {TensorId::consitency_module_pos_embed_0_weight, 2, 128, 4},
      {TensorId::consitency_module_blocks1_2_mlp_fc1_weight, 2, 512, 128},
      {TensorId::consitency_module_blocks2_0_attn_in_proj_weight, 2, 384, 128},
      {TensorId::consitency_module_loc_4_weight, 2, 200, 128},
      {TensorId::consitency_module_pi_4_weight, 2, 1, 128},
      {TensorId::consitency_module_pi_4_bias, 1, 1, 0},
  };
  for (const auto& e : shapes) {
    SCOPED_TRACE(kTensorTable[static_cast<size_t>(e.id)].name);
    const sharp::TensorShape sh = w.shape(e.id);
    EXPECT_EQ(sh.ndim, e.ndim);
    EXPECT_EQ(sh.dims[0], e.d0);
    EXPECT_EQ(sh.dims[1], e.d1);
  }
}

TEST(BlobLoaderVariant, LoadsAv2MaUnbiasedAndTinyMaBlobs) {
  ModelConfig unbiased = sharp::kAv2MaUnbiasedModelConfig;
  const BlobSpec spec = sharp::testing::MakeValidSpec(unbiased, 6);
  const AlignedBuffer b = Serialize(spec);
  WeightBlob w;
  ASSERT_STATUS(Load(b, unbiased, &w), Status::kOk);
  ExpectMatchesSpec(w, b, spec, unbiased);
  EXPECT_EQ(w.tensor(TensorId::scene_interact_inter_blocks_0_id_bias_logit), nullptr);
  EXPECT_NE(w.tensor(TensorId::consitency_module_norm_bias), nullptr);
  ASSERT_STATUS(Load(TinyMaBlob(), kTinyMaConfig, &w), Status::kOk);
  ExpectMatchesSpec(w, TinyMaBlob(), TinyMaSpec(), kTinyMaConfig);
}

TEST(BlobLoaderVariant, EngineOfTheOtherVariantRefusesTheBlob) {
  // Single-agent engines, multi-agent blobs.
  EXPECT_STATUS(Load(Av2MaBlob(), sharp::kAv2ModelConfig), Status::kBlobVariantMismatch);
  EXPECT_STATUS(Load(Av2MaBlob(), sharp::kAv2UnbiasedModelConfig), Status::kBlobVariantMismatch);
  EXPECT_STATUS(Load(TinyMaBlob(), kTinyConfig), Status::kBlobVariantMismatch);
  // Multi-agent engines, single-agent blobs.
  EXPECT_STATUS(Load(Av2Blob(), sharp::kAv2MaModelConfig), Status::kBlobVariantMismatch);
  EXPECT_STATUS(Load(Av2UnbiasedBlob(), sharp::kAv2MaUnbiasedModelConfig),
                Status::kBlobVariantMismatch);
  EXPECT_STATUS(Load(TinyBlob(), kTinyMaConfig), Status::kBlobVariantMismatch);
  // Before every other config difference (preset, dims, biased_interaction).
  EXPECT_STATUS(Load(TinyMaBlob(), sharp::kAv2ModelConfig), Status::kBlobVariantMismatch);
  EXPECT_STATUS(Load(Av2UnbiasedBlob(), sharp::kAv2MaModelConfig), Status::kBlobVariantMismatch);
  // Same variant, other config: still kBlobConfigMismatch.
  EXPECT_STATUS(Load(Av2MaBlob(), sharp::kAv2MaUnbiasedModelConfig), Status::kBlobConfigMismatch);
  EXPECT_STATUS(Load(TinyMaBlob(), sharp::kAv2MaModelConfig), Status::kBlobSizeMismatch);
  // multi_agent is compared as a variant (zero / non-zero) first, then exactly.
  BlobSpec two = TinyMaSpec();
  two.config[two.FindConfig("multi_agent")] = ConfigEntrySpec::Int("multi_agent", 2);
  EXPECT_STATUS(Load(Serialize(two), kTinyMaConfig), Status::kBlobConfigMismatch);
  EXPECT_STATUS(Load(Serialize(two), kTinyConfig), Status::kBlobVariantMismatch);
  // A first multi_agent entry decides; without a usable one the full comparison does.
  BlobSpec as_float = TinyMaSpec();
  as_float.config[as_float.FindConfig("multi_agent")] = ConfigEntrySpec::Float("multi_agent", 1.0);
  EXPECT_STATUS(Load(Serialize(as_float), kTinyConfig), Status::kBlobConfigMismatch);
  BlobSpec none = TinyMaSpec();
  none.config.erase(none.config.begin() + none.FindConfig("multi_agent"));
  EXPECT_STATUS(Load(Serialize(none), kTinyConfig), Status::kBlobConfigMismatch);
  EXPECT_STATUS(Load(Serialize(none), kTinyMaConfig), Status::kBlobConfigMismatch);
}

TEST(BlobLoaderVariant, ContainerChecksComeFirst) {
  AlignedBuffer b = TinyMaBlob();
  b[b.size() - 100] ^= 1;
  EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobCrcMismatch);
  b = TinyMaBlob();
  PutU32(&b, bo::kVersion, 2);
  Reseal(&b);
  EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobUnsupportedVersion);
}

TEST(BlobLoaderVariant, MultiAgentTensorMissing) {
  for (const char* name : {"decoder.new_mode_embed.weight", "consitency_module.actor_type_embed",
                           "consitency_module.blocks1.1.attn.out_proj.bias",
                           "consitency_module.blocks2.2.mlp.fc2.weight", "consitency_module.norm.weight",
                           "consitency_module.pi.4.bias"}) {
    SCOPED_TRACE(name);
    BlobSpec spec = TinyMaSpec();
    const int i = spec.FindTensor(name);
    ASSERT_GE(i, 0);
    spec.tensors.erase(spec.tensors.begin() + i);
    EXPECT_STATUS(Load(Serialize(spec), kTinyMaConfig), Status::kBlobTensorMissing);
  }
  {
    SCOPED_TRACE("an SA blob relabelled as MA");
    BlobSpec spec = TinySpec();
    spec.config = sharp::testing::ConfigEntriesFor(kTinyMaConfig);
    spec.layout_hash = sharp::testing::LayoutHash(kTinyMaConfig);
    EXPECT_STATUS(Load(Serialize(spec), kTinyMaConfig), Status::kBlobTensorMissing);
  }
}

TEST(BlobLoaderVariant, MultiAgentTensorInASingleAgentBlob) {
  for (const char* name : {"decoder.new_mode_embed.weight", "consitency_module.loc.0.weight"}) {
    SCOPED_TRACE(name);
    BlobSpec spec = TinySpec();
    spec.tensors.push_back(TinyMaSpec().tensors[TinyMaSpec().FindTensor(name)]);
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobUnexpectedTensor);
  }
  {
    SCOPED_TRACE("a consistency tensor without its prefix");
    BlobSpec spec = TinyMaSpec();
    spec.tensors[spec.FindTensor("consitency_module.blocks1.0.norm1.weight")].name =
        "blocks1.0.norm1.weight";
    EXPECT_STATUS(Load(Serialize(spec), kTinyMaConfig), Status::kBlobUnexpectedTensor);
  }
  {
    SCOPED_TRACE("wrong shape");
    BlobSpec spec = TinyMaSpec();
    auto& t = spec.tensors[spec.FindTensor("consitency_module.actor_type_embed")];
    t.dims[0] = 4;  // the SA model's 4 actor types
    t.values.resize(4 * 8);
    EXPECT_STATUS(Load(Serialize(spec), kTinyMaConfig), Status::kBlobTensorShapeMismatch);
  }
}

TEST(BlobLoaderVariant, LayoutSignatureOfTheMultiAgentBlob) {
  const std::string sig = sharp::testing::LayoutSignature(sharp::kAv2MaModelConfig);
  EXPECT_NE(sig.find("\ndecoder.mode_embed.weight:f32:6x128\ndecoder.new_mode_embed.weight:f32:6x128\n"),
            std::string::npos);
  EXPECT_NE(sig.find("\nstream_loc.4.bias:f32:200\nconsitency_module.actor_type_embed:f32:3x128\n"),
            std::string::npos);
  const std::string tail = "\nconsitency_module.pi.4.weight:f32:1x128\nconsitency_module.pi.4.bias:f32:1\n";
  ASSERT_GT(sig.size(), tail.size());
  EXPECT_EQ(sig.substr(sig.size() - tail.size()), tail);
  EXPECT_NE(sharp::testing::LayoutHash(sharp::kAv2MaModelConfig),
            sharp::testing::LayoutHash(sharp::kAv2ModelConfig));
  // A MA blob whose layout hash is the SA one (CRC redone): kBlobLayoutMismatch.
  AlignedBuffer b = TinyMaBlob();
  PutU64(&b, bo::kLayoutHash, sharp::testing::LayoutHash(kTinyConfig));
  Reseal(&b);
  EXPECT_STATUS(Load(b, kTinyMaConfig), Status::kBlobLayoutMismatch);
}

// ---- One test per documented status, in the doc's order -------------------------
TEST(BlobLoaderStatus, InvalidArgument) {
  WeightBlob w;
  const AlignedBuffer& b = TinyBlob();
  EXPECT_STATUS(Load(nullptr, b.size(), kTinyConfig, &w), Status::kInvalidArgument);
  EXPECT_STATUS(Load(nullptr, 0, kTinyConfig, &w), Status::kInvalidArgument);
  {
    AllocationCounter counter;
    const Status s = LoadWeightBlob(b.data(), b.size(), kTinyConfig, nullptr);
    EXPECT_EQ(counter.count(), 0u);
    EXPECT_STATUS(s, Status::kInvalidArgument);
  }
  // A configuration the generated table cannot describe is an impossible argument.
  ModelConfig c = kTinyConfig;
  c.preset = nullptr;
  EXPECT_STATUS(Load(b, c, &w), Status::kInvalidArgument);
  c = kTinyConfig;
  c.encoder_depth = 5;  // deeper than the generated layout
  EXPECT_STATUS(Load(b, c, &w), Status::kInvalidArgument);
  c = kTinyConfig;
  c.interaction_depth = 0;
  EXPECT_STATUS(Load(b, c, &w), Status::kInvalidArgument);
  c = kTinyConfig;
  c.decoder_depth = -1;
  EXPECT_STATUS(Load(b, c, &w), Status::kInvalidArgument);
  c = kTinyConfig;
  c.embed_dim = 0;
  EXPECT_STATUS(Load(b, c, &w), Status::kInvalidArgument);
  c = kTinyConfig;
  c.num_modes = -6;
  EXPECT_STATUS(Load(b, c, &w), Status::kInvalidArgument);
  c = kTinyConfig;
  c.embed_dim = int64_t{1} << 31;  // 3 * D overflows a uint32 dimension
  EXPECT_STATUS(Load(b, c, &w), Status::kInvalidArgument);
  c = kTinyConfig;
  c.mlp_hidden = int64_t{1} << 40;
  EXPECT_STATUS(Load(b, c, &w), Status::kInvalidArgument);
  // Arguments are checked before the blob: null beats misaligned.
  EXPECT_STATUS(Load(nullptr, 1, c, &w), Status::kInvalidArgument);
}

TEST(BlobLoaderStatus, Misaligned) {
  for (size_t shift : {1u, 2u, 4u, 8u, 16u, 32u, 63u}) {
    SCOPED_TRACE(shift);
    const AlignedBuffer b = TinyBlob().Realigned(shift);
    ASSERT_NE(reinterpret_cast<uintptr_t>(b.data()) % 64, 0u);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobMisaligned);
    // Even when it is also too short.
    EXPECT_STATUS(Load(b.data(), 10, kTinyConfig, nullptr), Status::kInvalidArgument);
    WeightBlob w;
    EXPECT_STATUS(Load(b.data(), 10, kTinyConfig, &w), Status::kBlobMisaligned);
  }
}

TEST(BlobLoaderStatus, Truncated) {
  const AlignedBuffer& b = TinyBlob();
  WeightBlob w;
  for (size_t size : {size_t{0}, size_t{1}, size_t{64}, size_t{127}, size_t{128}, size_t{129},
                      size_t{4096}, b.size() / 2, b.size() - 4, b.size() - 1}) {
    SCOPED_TRACE(size);
    EXPECT_STATUS(Load(b.data(), size, kTinyConfig, &w), Status::kBlobTruncated);
    // A copy of exactly `size` bytes (ends where its allocation ends: ASan
    // would see a read past it).
    const AlignedBuffer exact(b.data(), size);
    EXPECT_STATUS(Load(exact.data(), size, kTinyConfig, &w), Status::kBlobTruncated);
  }
  // A consistent header whose file_size claims more than the buffer holds
  // (data_size grown with it, so the header itself is coherent).
  for (uint64_t extra : {uint64_t{64}, uint64_t{4096}, uint64_t{1} << 40}) {
    SCOPED_TRACE(extra);
    AlignedBuffer t = b;
    PutU64(&t, bo::kFileSize, GetU64(b, bo::kFileSize) + extra);
    PutU64(&t, bo::kDataSize, GetU64(b, bo::kDataSize) + extra);
    EXPECT_STATUS(Load(t, kTinyConfig), Status::kBlobTruncated);
    Reseal(&t);
    EXPECT_STATUS(Load(t, kTinyConfig), Status::kBlobTruncated);
  }
  // Identity comes before size: 200 bytes of garbage are not a blob at all.
  AlignedBuffer garbage(200);
  for (size_t i = 0; i < garbage.size(); ++i) garbage[i] = 0xEE;
  EXPECT_STATUS(Load(garbage, kTinyConfig), Status::kBlobBadMagic);
}

TEST(BlobLoaderStatus, BadMagic) {
  for (size_t i = 0; i < 8; ++i) {
    SCOPED_TRACE(i);
    AlignedBuffer b = TinyBlob();
    b[bo::kMagic + i] ^= 0x20;
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobBadMagic);
  }
  BlobSpec spec = TinySpec();
  spec.magic = {'G', 'G', 'U', 'F', 3, 0, 0, 0};
  EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobBadMagic);
  // The magic comes before the endian marker and the rest of the header.
  AlignedBuffer b = TinyBlob();
  b[0] = 'X';
  PutU32(&b, bo::kEndianMarker, 0x0D0C0B0Au);
  PutU32(&b, bo::kHeaderSize, 7);
  EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobBadMagic);
}

TEST(BlobLoaderStatus, WrongEndianness) {
  BlobSpec spec = TinySpec();
  spec.endian_marker = 0x0D0C0B0Au;  // bytes 0A 0B 0C 0D: the writer's bytes read the other way
  AlignedBuffer b = Serialize(spec);
  EXPECT_EQ(b[bo::kEndianMarker], 0x0A);
  EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobWrongEndianness);
  // Before the other header checks and the version.
  PutU32(&b, bo::kAlignment, 16);
  PutU32(&b, bo::kVersion, 9);
  EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobWrongEndianness);
}

TEST(BlobLoaderStatus, BadHeader) {
  const AlignedBuffer& valid = TinyBlob();
  const uint64_t data_offset = GetU64(valid, bo::kDataOffset);
  const uint64_t file_size = GetU64(valid, bo::kFileSize);
  struct Edit {
    const char* what;
    size_t offset;
    int bytes;
    uint64_t value;
  };
  const Edit edits[] = {
      {"endian marker otherwise wrong", bo::kEndianMarker, 4, 0x0A0B0C0Eu},
      {"endian marker zero", bo::kEndianMarker, 4, 0},
      {"endian marker half swapped", bo::kEndianMarker, 4, 0x0B0A0D0Cu},
      {"header_size 64", bo::kHeaderSize, 4, 64},
      {"header_size 256", bo::kHeaderSize, 4, 256},
      {"alignment 32", bo::kAlignment, 4, 32},
      {"alignment 0", bo::kAlignment, 4, 0},
      {"config_count 65", bo::kConfigCount, 4, 65},
      {"config_count 2^32-1", bo::kConfigCount, 4, 0xFFFFFFFFu},
      {"config_count 19 (table_offset then wrong)", bo::kConfigCount, 4, 19},
      {"tensor_count 1025", bo::kTensorCount, 4, 1025},
      {"tensor_count 2^32-1", bo::kTensorCount, 4, 0xFFFFFFFFu},
      {"tensor_count +1 (data_offset then wrong)", bo::kTensorCount, 4,
       GetU32(valid, bo::kTensorCount) + 1},
      {"config_offset 0", bo::kConfigOffset, 8, 0},
      {"config_offset 192", bo::kConfigOffset, 8, 192},
      {"table_offset +64", bo::kTableOffset, 8, GetU64(valid, bo::kTableOffset) + 64},
      {"table_offset huge", bo::kTableOffset, 8, ~uint64_t{0}},
      {"data_offset +64", bo::kDataOffset, 8, data_offset + 64},
      {"data_offset -64", bo::kDataOffset, 8, data_offset - 64},
      {"data_offset unaligned", bo::kDataOffset, 8, data_offset + 1},
      {"data_offset huge", bo::kDataOffset, 8, ~uint64_t{0} - 63},
      {"data_size +64", bo::kDataSize, 8, GetU64(valid, bo::kDataSize) + 64},
      {"data_size -64", bo::kDataSize, 8, GetU64(valid, bo::kDataSize) - 64},
      {"data_size not a multiple of 64", bo::kDataSize, 8, GetU64(valid, bo::kDataSize) - 4},
      {"data_size huge (sum overflows)", bo::kDataSize, 8, ~uint64_t{0} - 63},
      {"file_size too small", bo::kFileSize, 8, file_size - 64},
      {"file_size -1", bo::kFileSize, 8, file_size - 1},
      {"file_size 0", bo::kFileSize, 8, 0},
      {"file_size 4", bo::kFileSize, 8, 4},
      {"file_size 132", bo::kFileSize, 8, 132},
      {"reserved byte 0", bo::kReserved, 1, 1},
      {"reserved byte 7", bo::kReserved + 7, 1, 0x80},
  };
  for (const Edit& e : edits) {
    SCOPED_TRACE(e.what);
    AlignedBuffer b = valid;
    if (e.bytes == 1) b[e.offset] = static_cast<uint8_t>(e.value);
    if (e.bytes == 4) PutU32(&b, e.offset, static_cast<uint32_t>(e.value));
    if (e.bytes == 8) PutU64(&b, e.offset, e.value);
    // Without and with the CRC redone: the header comes before the CRC.
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobBadHeader);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobBadHeader);
    // The version is checked before the header: a future format may lay it out differently.
    // (Except a wrong endian marker, which comes first of all.)
    PutU32(&b, bo::kVersion, 2);
    const bool marker_edit = e.offset == bo::kEndianMarker;
    EXPECT_STATUS(Load(b, kTinyConfig), marker_edit ? Status::kBlobBadHeader : Status::kBlobUnsupportedVersion);
  }
  // Producer text is free: any bytes load.
  AlignedBuffer b = valid;
  for (size_t i = 0; i < 32; ++i) b[bo::kProducer + i] = static_cast<uint8_t>(0xC0 + i);
  RecomputeCrc(&b);
  WeightBlob w;
  EXPECT_STATUS(Load(b, kTinyConfig, &w), Status::kOk);
  EXPECT_EQ(std::strlen(w.producer()), 32u);
}

TEST(BlobLoaderStatus, BadHeaderConfigHashAndEntryStructure) {
  // These come after the CRC: each edit has the CRC redone (and, where the
  // target is not the hash itself, the config hash too).
  {
    SCOPED_TRACE("config_hash edited");
    AlignedBuffer b = TinyBlob();
    PutU64(&b, bo::kConfigHash, GetU64(b, bo::kConfigHash) ^ 1);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobBadHeader);
  }
  {
    SCOPED_TRACE("config entry edited, hash not redone");
    AlignedBuffer b = TinyBlob();
    b[sharp::testing::ConfigEntryOffset(1) + bo::kCfgValue] ^= 1;  // embed_dim
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobBadHeader);
    RecomputeConfigHash(&b);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobSizeMismatch);  // embed_dim is a size key
  }
  struct Edit {
    const char* what;
    void (*apply)(BlobSpec*);
  };
  const Edit edits[] = {
      {"key not NUL-terminated", [](BlobSpec* s) { s->config[2].key = std::string(32, 'k'); }},
      {"key of the first entry not NUL-terminated",
       [](BlobSpec* s) { s->config[0].key = "preset" + std::string(26, '_'); }},
      {"bytes after the key's NUL", [](BlobSpec* s) { s->config[4].key = std::string("num_modes\0x", 11); }},
      {"reserved not 0", [](BlobSpec* s) { s->config[5].reserved = 1; }},
      {"int value padding not 0", [](BlobSpec* s) { s->config[1].value[8] = 1; }},
      {"int value last padding byte", [](BlobSpec* s) { s->config[1].value[23] = 0x80; }},
      {"float value padding not 0", [](BlobSpec* s) { s->config[18].value[16] = 1; }},
      {"string value not NUL-terminated",
       [](BlobSpec* s) { s->config[0] = ConfigEntrySpec::String("preset", std::string(24, 'p')); }},
      {"bytes after the string's NUL", [](BlobSpec* s) { s->config[0].value[10] = 'z'; }},
  };
  for (const Edit& e : edits) {
    SCOPED_TRACE(e.what);
    BlobSpec spec = TinySpec();
    e.apply(&spec);
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobBadHeader);
  }
}

TEST(BlobLoaderStatus, UnsupportedVersion) {
  for (uint32_t version : {0u, 2u, 100u, 0xFFFFFFFFu}) {
    SCOPED_TRACE(version);
    AlignedBuffer b = TinyBlob();
    PutU32(&b, bo::kVersion, version);
    // The version comes before the CRC: with or without it redone.
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobUnsupportedVersion);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobUnsupportedVersion);
  }
}

TEST(BlobLoaderStatus, CrcMismatch) {
  const AlignedBuffer& valid = TinyBlob();
  const size_t n = valid.size();
  const size_t spots[] = {bo::kConfigHash, bo::kLayoutHash, bo::kProducer,
                          sharp::testing::ConfigEntryOffset(0), TensorEntry(valid, 0) + 3,
                          TensorEntry(valid, 100) + bo::kTenOffset + 1,
                          static_cast<size_t>(GetU64(valid, bo::kDataOffset)), n / 2, n - 5,
                          n - 4, n - 1};
  for (size_t at : spots) {
    SCOPED_TRACE(at);
    AlignedBuffer b = valid;
    b[at] ^= 0x01;
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobCrcMismatch);
  }
  // A config edit with the config hash redone but not the CRC: CRC first.
  AlignedBuffer b = valid;
  b[sharp::testing::ConfigEntryOffset(1) + bo::kCfgValue] ^= 1;
  RecomputeConfigHash(&b);
  EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobCrcMismatch);
}

TEST(BlobLoaderStatus, ConfigMismatch) {
  struct Edit {
    const char* what;
    void (*apply)(BlobSpec*);
  };
  const Edit edits[] = {
      {"wrong int value, last int key before multi_agent",
       [](BlobSpec* s) { s->config[16] = ConfigEntrySpec::Int("biased_interaction", 0); }},
      {"multi_agent 1 given as float (the variant check needs an int)",
       [](BlobSpec* s) { s->config[17] = ConfigEntrySpec::Float("multi_agent", 1.0); }},
      {"wrong float value (float32 rounding of 0.1)",
       [](BlobSpec* s) { s->config[18] = ConfigEntrySpec::Float("frame_rate", double{0.1f}); }},
      {"radius with its sign flipped",
       [](BlobSpec* s) { s->config[19] = ConfigEntrySpec::Float("radius", -150.0); }},
      {"wrong string", [](BlobSpec* s) { s->config[0] = ConfigEntrySpec::String("preset", "av2"); }},
      {"string prefix", [](BlobSpec* s) { s->config[0] = ConfigEntrySpec::String("preset", "tin"); }},
      {"string longer", [](BlobSpec* s) { s->config[0] = ConfigEntrySpec::String("preset", "tiny2"); }},
      {"int given as float",
       [](BlobSpec* s) { s->config[1] = ConfigEntrySpec::Float("embed_dim", 8.0); }},
      {"float given as int", [](BlobSpec* s) { s->config[19] = ConfigEntrySpec::Int("radius", 150); }},
      {"string given as int", [](BlobSpec* s) { s->config[0] = ConfigEntrySpec::Int("preset", 0); }},
      {"unknown type 0", [](BlobSpec* s) { s->config[2].type = 0; }},
      {"unknown type 7", [](BlobSpec* s) { s->config[2].type = 7; }},
      {"missing key (last)", [](BlobSpec* s) { s->config.pop_back(); }},
      {"missing key (first)", [](BlobSpec* s) { s->config.erase(s->config.begin()); }},
      {"no config at all", [](BlobSpec* s) { s->config.clear(); }},
      {"unknown key", [](BlobSpec* s) { s->config.push_back(ConfigEntrySpec::Int("mlp_ratio", 4)); }},
      {"unknown key replacing a known one",
       [](BlobSpec* s) { s->config[6] = ConfigEntrySpec::Int("history_step", 10); }},
      {"empty key", [](BlobSpec* s) { s->config.push_back(ConfigEntrySpec::Int("", 0)); }},
      {"duplicate key with the same value",
       [](BlobSpec* s) { s->config.push_back(s->config[1]); }},
      {"key case differs", [](BlobSpec* s) { s->config[1].key = "Embed_dim"; }},
  };
  for (const Edit& e : edits) {
    SCOPED_TRACE(e.what);
    BlobSpec spec = TinySpec();
    e.apply(&spec);
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobConfigMismatch);
  }
  // Config comes before every tensor check: a blob for a config with other
  // dims (its shapes all differ) is named a size mismatch.
  ModelConfig other = kTinyConfig;
  other.embed_dim = 16;
  EXPECT_STATUS(Load(Serialize(sharp::testing::MakeValidSpec(other)), kTinyConfig),
                Status::kBlobSizeMismatch);
  // Every field of ModelConfig is compared: sizes with kBlobSizeMismatch,
  // the rest with kBlobConfigMismatch.
  for (int field = 0; field < 20; ++field) {
    SCOPED_TRACE(field);
    ModelConfig c = kTinyConfig;
    switch (field) {
      case 0: c.preset = "tinY"; break;
      case 1: c.embed_dim = 16; break;
      case 2: c.num_heads = 4; break;
      case 3: c.mlp_hidden = 32; break;
      case 4: c.num_modes = 3; break;
      case 5: c.future_steps = 3; break;
      case 6: c.history_steps = 11; break;
      case 7: c.actor_types = 4; break;
      case 8: c.hist_features = 6; break;
      case 9: c.pose_features = 7; break;
      case 10: c.lane_points = 21; break;
      case 11: c.encoder_depth = 3; break;  // shallower than the blob: a size
      case 12: c.decoder_depth = 2; break;
      case 13: c.target_depth = 1; break;
      case 14: c.interaction_depth = 1; break;
      case 15: c.target_offset = 0; break;
      case 16: c.biased_interaction = 0; break;
      case 17: continue;  // the variant: kBlobVariantMismatch (BlobLoaderVariant)
      case 18: c.frame_rate = 0.2; break;
      case 19: c.radius = 150.5; break;
    }
    const bool size_key = field >= 1 && field <= 15;
    EXPECT_STATUS(Load(TinyBlob(), c), size_key ? Status::kBlobSizeMismatch : Status::kBlobConfigMismatch);
  }
}

// Sizes are named before the other keys (preset, biased, frame, radius) and
// after the variant; a size key of another type is a plain config mismatch.
TEST(BlobLoaderStatus, SizeMismatch) {
  BlobSpec both = TinySpec();
  both.config[0] = ConfigEntrySpec::String("preset", "av2");
  both.config[1] = ConfigEntrySpec::Int("embed_dim", 16);
  EXPECT_STATUS(Load(Serialize(both), kTinyConfig), Status::kBlobSizeMismatch);
  BlobSpec radius = TinySpec();
  radius.config[19] = ConfigEntrySpec::Float("radius", 100.0);
  radius.config[4] = ConfigEntrySpec::Int("num_modes", 5);
  EXPECT_STATUS(Load(Serialize(radius), kTinyConfig), Status::kBlobSizeMismatch);
  BlobSpec as_float = TinySpec();
  as_float.config[1] = ConfigEntrySpec::Float("embed_dim", 8.0);
  EXPECT_STATUS(Load(Serialize(as_float), kTinyConfig), Status::kBlobConfigMismatch);
  BlobSpec variant = TinyMaSpec();
  variant.config[1] = ConfigEntrySpec::Int("embed_dim", 16);
  EXPECT_STATUS(Load(Serialize(variant), kTinyConfig), Status::kBlobVariantMismatch);
  // The official presets' blobs refuse each other's engines.
  const ModelConfig* presets[] = {&sharp::kAv2ModelConfig, &sharp::kAv1ModelConfig, &sharp::kNuscenesModelConfig};
  for (const ModelConfig* blob_cfg : presets) {
    const AlignedBuffer b = Serialize(sharp::testing::MakeValidSpec(*blob_cfg, 3));
    for (const ModelConfig* engine_cfg : presets) {
      SCOPED_TRACE(std::string(blob_cfg->preset) + " blob, " + engine_cfg->preset + " engine");
      EXPECT_STATUS(Load(b, *engine_cfg), blob_cfg == engine_cfg ? Status::kOk : Status::kBlobSizeMismatch);
    }
  }
}

// A shallower network's blob holds exactly its own blocks (the first ones of
// the generated layout); the loader finds each and no other.
TEST(BlobLoaderDepth, ShallowConfigurationHoldsItsFirstBlocks) {
  ModelConfig c = kTinyConfig;
  c.preset = "custom";
  c.encoder_depth = 2;
  c.decoder_depth = 1;
  c.target_depth = 1;
  c.interaction_depth = 1;
  const BlobSpec spec = sharp::testing::MakeValidSpec(c, 4);
  EXPECT_EQ(spec.FindTensor("h_embed.1.norm1.weight") >= 0, true);
  EXPECT_EQ(spec.FindTensor("h_embed.2.norm1.weight"), -1);
  EXPECT_EQ(spec.FindTensor("blocks.2.norm1.weight"), -1);
  EXPECT_EQ(spec.FindTensor("decoder.lane_blks.1.norm1.weight"), -1);
  EXPECT_EQ(spec.FindTensor("target_blocks.1.norm1.weight"), -1);
  EXPECT_EQ(spec.FindTensor("scene_interact.inter_blocks.1.norm1.weight"), -1);
  const AlignedBuffer b = Serialize(spec);
  WeightBlob w;
  ASSERT_STATUS(Load(b, c, &w), Status::kOk);
  EXPECT_NE(w.tensor(sharp::blob::TensorId::h_embed_1_norm1_weight), nullptr);
  EXPECT_EQ(w.tensor(sharp::blob::TensorId::h_embed_2_norm1_weight), nullptr);
  EXPECT_EQ(w.tensor(sharp::blob::TensorId::decoder_target_blks_1_mlp_fc2_bias), nullptr);
  EXPECT_NE(w.tensor(sharp::blob::TensorId::decoder_target_blks_0_mlp_fc2_bias), nullptr);
  // The full-depth blob's extra blocks are unexpected for the shallow engine;
  // the shallow blob lacks blocks the full-depth one needs: both are sizes.
  ModelConfig full = kTinyConfig;
  full.preset = "custom";
  EXPECT_STATUS(Load(Serialize(sharp::testing::MakeValidSpec(full, 4)), c), Status::kBlobSizeMismatch);
  EXPECT_STATUS(Load(b, full), Status::kBlobSizeMismatch);
  // With the depth keys edited to match, the tensor table decides.
  BlobSpec lying = sharp::testing::MakeValidSpec(full, 4);
  lying.config[11] = ConfigEntrySpec::Int("encoder_depth", 2);
  lying.config[12] = ConfigEntrySpec::Int("decoder_depth", 1);
  lying.config[13] = ConfigEntrySpec::Int("target_depth", 1);
  lying.config[14] = ConfigEntrySpec::Int("interaction_depth", 1);
  EXPECT_STATUS(Load(Serialize(lying), c), Status::kBlobUnexpectedTensor);
}

TEST(BlobLoaderStatus, BadTensorEntry) {
  const AlignedBuffer& valid = TinyBlob();
  struct Edit {
    const char* what;
    size_t entry;
    size_t field;
    int bytes;
    uint64_t value;
  };
  const size_t last = GetU32(valid, bo::kTensorCount) - 1;
  const uint64_t nbytes0 = GetU64(valid, TensorEntry(valid, 0) + bo::kTenNbytes);
  const Edit edits[] = {
      {"ndim 5", 0, bo::kTenNdim, 4, 5},
      {"ndim 2^32-1", 3, bo::kTenNdim, 4, 0xFFFFFFFFu},
      {"nbytes + 4", 0, bo::kTenNbytes, 8, nbytes0 + 4},
      {"nbytes 0", 0, bo::kTenNbytes, 8, 0},
      {"nbytes huge", last, bo::kTenNbytes, 8, ~uint64_t{0}},
      {"dim changed (nbytes then wrong)", 0, bo::kTenDims, 4, 9},
      {"unused dim not 0", 0, bo::kTenDims + 12, 4, 1},
      {"reserved not 0", last, bo::kTenReserved, 8, 1},
      {"reserved high byte", 7, bo::kTenReserved + 7, 1, 0x80},
      {"bytes after the name's NUL", 2, bo::kTenName + 79, 1, 'x'},
  };
  for (const Edit& e : edits) {
    SCOPED_TRACE(e.what);
    AlignedBuffer b = valid;
    const size_t at = TensorEntry(b, e.entry) + e.field;
    if (e.bytes == 1) b[at] = static_cast<uint8_t>(e.value);
    if (e.bytes == 4) PutU32(&b, at, static_cast<uint32_t>(e.value));
    if (e.bytes == 8) PutU64(&b, at, e.value);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobBadTensorEntry);
  }
  {
    SCOPED_TRACE("name not NUL-terminated");
    AlignedBuffer b = valid;
    std::memset(b.data() + TensorEntry(b, 4), 'n', 80);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobBadTensorEntry);
  }
  {
    SCOPED_TRACE("4 x product(dims) overflows uint64");
    AlignedBuffer b = valid;
    const size_t e = TensorEntry(b, 1);
    PutU32(&b, e + bo::kTenNdim, 4);
    for (int k = 0; k < 4; ++k) PutU32(&b, e + bo::kTenDims + 4 * k, 0xFFFFFFFFu);
    PutU64(&b, e + bo::kTenNbytes, 0xFFFFFFFFFFFFFFFCull);  // 4 x (2^32-1)^4 mod 2^64 would be ...
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobBadTensorEntry);
    // Also with nbytes = the product wrapped around modulo 2^64.
    uint64_t wrapped = 4;
    for (int k = 0; k < 4; ++k) wrapped *= 0xFFFFFFFFull;
    PutU64(&b, e + bo::kTenNbytes, wrapped);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobBadTensorEntry);
  }
  {
    // Entry checks run over the whole table before the offset checks: a bad
    // entry late in the table beats a misaligned offset early in it.
    AlignedBuffer b = valid;
    PutU64(&b, TensorEntry(b, 0) + bo::kTenOffset, GetU64(b, TensorEntry(b, 0) + bo::kTenOffset) + 4);
    PutU32(&b, TensorEntry(b, last) + bo::kTenNdim, 9);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobBadTensorEntry);
  }
}

TEST(BlobLoaderStatus, MisalignedOffset) {
  const AlignedBuffer& valid = TinyBlob();
  for (uint64_t delta : {1u, 4u, 32u, 63u}) {
    for (size_t entry : {size_t{0}, size_t{1}, size_t{GetU32(valid, bo::kTensorCount) - 1}}) {
      SCOPED_TRACE(delta);
      SCOPED_TRACE(entry);
      AlignedBuffer b = valid;
      const size_t at = TensorEntry(b, entry) + bo::kTenOffset;
      PutU64(&b, at, GetU64(b, at) + delta);
      RecomputeCrc(&b);
      EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobMisalignedOffset);
    }
  }
  // Before bounds: a misaligned offset far out of bounds is "misaligned".
  AlignedBuffer b = valid;
  PutU64(&b, TensorEntry(b, 9) + bo::kTenOffset, ~uint64_t{0});
  RecomputeCrc(&b);
  EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobMisalignedOffset);
}

TEST(BlobLoaderStatus, OffsetOutOfBounds) {
  const AlignedBuffer& valid = TinyBlob();
  const size_t last = GetU32(valid, bo::kTensorCount) - 1;
  const uint64_t data_offset = GetU64(valid, bo::kDataOffset);
  const uint64_t data_end = GetU64(valid, bo::kFileSize) - 4;
  struct Case {
    const char* what;
    size_t entry;
    uint64_t offset;
  };
  const Case cases[] = {
      {"offset 0 (the header)", 0, 0},
      {"offset in the table", 0, data_offset - 64},
      {"last tensor starting at the end of the data", last, data_end},  // a multiple of 64
      {"last tensor past the file", last, data_end + 64},
      {"huge offset", last, ~uint64_t{0} - 63},
      {"offset + nbytes wraps around", 5, ~uint64_t{0} - 63 - 64 * 1024},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    AlignedBuffer b = valid;
    PutU64(&b, TensorEntry(b, c.entry) + bo::kTenOffset, c.offset);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobOffsetOutOfBounds);
  }
  {
    // The last tensor claims more data (consistent dims and nbytes) than the
    // file holds: out of bounds, checked before its shape.
    SCOPED_TRACE("last tensor extends into the CRC");
    AlignedBuffer b = valid;
    const size_t e = TensorEntry(b, last);
    const uint32_t dim0 = GetU32(b, e + bo::kTenDims);
    PutU32(&b, e + bo::kTenDims, dim0 + 16);
    PutU64(&b, e + bo::kTenNbytes, 4ull * (dim0 + 16));
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobOffsetOutOfBounds);
  }
  {
    // Bounds come before overlap: entry 3 overlaps entry 2 and entry 7 is out.
    AlignedBuffer b = valid;
    PutU64(&b, TensorEntry(b, 3) + bo::kTenOffset, GetU64(b, TensorEntry(b, 2) + bo::kTenOffset));
    PutU64(&b, TensorEntry(b, 7) + bo::kTenOffset, 0);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobOffsetOutOfBounds);
  }
}

TEST(BlobLoaderStatus, OffsetOverlap) {
  const AlignedBuffer& valid = TinyBlob();
  auto offset_of = [&](size_t i) { return GetU64(valid, TensorEntry(valid, i) + bo::kTenOffset); };
  struct Case {
    const char* what;
    size_t entry;
    uint64_t offset;
  };
  const Case cases[] = {
      {"same start as the previous tensor", 1, offset_of(0)},
      {"inside the previous tensor", 51, offset_of(50) + 64},
      {"before the previous tensor", 20, offset_of(10)},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    AlignedBuffer b = valid;
    PutU64(&b, TensorEntry(b, c.entry) + bo::kTenOffset, c.offset);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobOffsetOverlap);
  }
  {
    // Two entries pointing at each other's data (offsets decreasing).
    SCOPED_TRACE("swapped offsets");
    AlignedBuffer b = valid;
    PutU64(&b, TensorEntry(b, 30) + bo::kTenOffset, offset_of(31));
    PutU64(&b, TensorEntry(b, 31) + bo::kTenOffset, offset_of(30));
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobOffsetOverlap);
  }
  {
    // A tensor whose nbytes grew (dims consistent) into the next one.
    SCOPED_TRACE("grown into the next tensor");
    AlignedBuffer b = valid;
    const size_t e = TensorEntry(b, 0);  // h_proj.weight [8, 5]
    PutU32(&b, e + bo::kTenDims, 80);
    PutU64(&b, e + bo::kTenNbytes, 4ull * 80 * 5);
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobOffsetOverlap);
  }
}

TEST(BlobLoaderStatus, UnexpectedTensor) {
  struct Edit {
    const char* what;
    void (*apply)(BlobSpec*);
  };
  const Edit edits[] = {
      {"renamed tensor", [](BlobSpec* s) { s->tensors[7].name = "h_embed.0.attn.in_proj_weights"; }},
      {"name with the model. prefix", [](BlobSpec* s) { s->tensors[0].name = "model.h_proj.weight"; }},
      {"BatchNorm that should have been folded",
       [](BlobSpec* s) {
         auto t = s->tensors[s->FindTensor("lane_embed.first_conv.0.bias")];
         t.name = "lane_embed.first_conv.1.running_mean";
         s->tensors.insert(s->tensors.begin() + s->FindTensor("lane_embed.first_conv.0.bias") + 1, t);
       }},
      {"extra tensor at the end",
       [](BlobSpec* s) {
         auto t = s->tensors.back();
         t.name = "extra";
         s->tensors.push_back(t);
       }},
      {"empty name", [](BlobSpec* s) { s->tensors[3].name = ""; }},
  };
  for (const Edit& e : edits) {
    SCOPED_TRACE(e.what);
    BlobSpec spec = TinySpec();
    e.apply(&spec);
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobUnexpectedTensor);
  }
  {
    // A tensor whose feature is off: id_bias_logit in an unbiased blob.
    SCOPED_TRACE("feature off");
    ModelConfig unbiased = kTinyConfig;
    unbiased.biased_interaction = 0;
    BlobSpec spec = sharp::testing::MakeValidSpec(unbiased);
    BlobSpec biased = TinySpec();
    const int bias = biased.FindTensor("scene_interact.inter_blocks.0.id_bias_logit");
    const int after = spec.FindTensor("scene_interact.inter_blocks.0.mlp.fc2.bias");
    ASSERT_GE(bias, 0);
    ASSERT_GE(after, 0);
    spec.tensors.insert(spec.tensors.begin() + after + 1, biased.tensors[bias]);
    EXPECT_STATUS(Load(Serialize(spec), unbiased), Status::kBlobUnexpectedTensor);
  }
  {
    // Before duplicates, over the whole table.
    BlobSpec spec = TinySpec();
    spec.tensors.insert(spec.tensors.begin() + 1, spec.tensors[0]);
    spec.tensors.back().name = "nope";
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobUnexpectedTensor);
  }
}

TEST(BlobLoaderStatus, DuplicateTensor) {
  for (size_t i : {size_t{0}, size_t{44}, TinySpec().tensors.size() - 1}) {
    SCOPED_TRACE(i);
    BlobSpec spec = TinySpec();
    spec.tensors.insert(spec.tensors.begin() + i + 1, spec.tensors[i]);
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobDuplicateTensor);
  }
  {
    // Duplicated far apart, and replacing another (which is then missing).
    BlobSpec spec = TinySpec();
    spec.tensors[100] = spec.tensors[3];
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobDuplicateTensor);
  }
  {
    // Before dtype and shape over the whole table.
    BlobSpec spec = TinySpec();
    spec.tensors[0].dtype = 2;
    spec.tensors[1].dims[0] += 1;
    spec.tensors[1].values.resize(spec.tensors[1].values.size() + 1);
    spec.tensors.push_back(spec.tensors[10]);
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobDuplicateTensor);
  }
}

TEST(BlobLoaderStatus, TensorDtypeMismatch) {
  for (uint32_t dtype : {0u, 2u, 3u, 0x101u, 0xFFFFFFFFu}) {
    SCOPED_TRACE(dtype);
    BlobSpec spec = TinySpec();
    spec.tensors[12].dtype = dtype;  // nbytes stays 4 x product(dims)
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobTensorDtypeMismatch);
  }
  // Before shape.
  BlobSpec spec = TinySpec();
  spec.tensors[0].dims = {5, 8, 0, 0};  // transposed
  spec.tensors.back().dtype = 2;
  EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobTensorDtypeMismatch);
}

TEST(BlobLoaderStatus, TensorShapeMismatch) {
  struct Edit {
    const char* what;
    void (*apply)(BlobSpec*);
  };
  const Edit edits[] = {
      {"transposed (same nbytes)",
       [](BlobSpec* s) { s->tensors[0].dims = {5, 8, 0, 0}; }},  // h_proj.weight [D=8, HIN=5]
      {"grown", [](BlobSpec* s) {
         auto& t = s->tensors[s->FindTensor("decoder.mode_embed.weight")];
         t.dims[0] += 1;
         t.values.resize(t.values.size() + 8);
       }},
      {"shrunk", [](BlobSpec* s) {
         auto& t = s->tensors[s->FindTensor("lane_embed.second_conv.0.weight")];
         t.dims[1] = 256;
         t.values.resize(t.values.size() / 2);
       }},
      {"conv weight without its trailing 1",
       [](BlobSpec* s) {
         auto& t = s->tensors[s->FindTensor("lane_embed.first_conv.3.weight")];
         t.ndim = 2;
         t.dims[2] = 0;
       }},
      {"scalar stored as [1]",
       [](BlobSpec* s) {
         auto& t = s->tensors[s->FindTensor("scene_interact.inter_blocks.1.id_bias_logit")];
         t.ndim = 1;
         t.dims[0] = 1;
       }},
      {"vector stored with an extra 1",
       [](BlobSpec* s) {
         auto& t = s->tensors.back();
         t.dims[t.ndim++] = 1;
       }},
  };
  for (const Edit& e : edits) {
    SCOPED_TRACE(e.what);
    BlobSpec spec = TinySpec();
    e.apply(&spec);
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobTensorShapeMismatch);
  }
  // Before missing.
  BlobSpec spec = TinySpec();
  spec.tensors[0].dims = {5, 8, 0, 0};
  spec.tensors.pop_back();
  EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobTensorShapeMismatch);
}

TEST(BlobLoaderStatus, TensorMissing) {
  for (size_t i : {size_t{0}, size_t{150}, TinySpec().tensors.size() - 1}) {
    SCOPED_TRACE(i);
    BlobSpec spec = TinySpec();
    spec.tensors.erase(spec.tensors.begin() + i);
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobTensorMissing);
  }
  {
    SCOPED_TRACE("biased blob without its id_bias_logit");
    BlobSpec spec = TinySpec();
    spec.tensors.erase(spec.tensors.begin() +
                       spec.FindTensor("scene_interact.inter_blocks.1.id_bias_logit"));
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobTensorMissing);
  }
  {
    SCOPED_TRACE("empty table");
    BlobSpec spec = TinySpec();
    spec.tensors.clear();
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobTensorMissing);
  }
  {
    SCOPED_TRACE("unbiased blob loaded as a biased config");
    ModelConfig unbiased = kTinyConfig;
    unbiased.biased_interaction = 0;
    BlobSpec spec = sharp::testing::MakeValidSpec(unbiased);
    spec.config = sharp::testing::ConfigEntriesFor(kTinyConfig);  // claims to be biased
    spec.layout_hash = sharp::testing::LayoutHash(kTinyConfig);
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobTensorMissing);
  }
}

TEST(BlobLoaderStatus, LayoutMismatch) {
  {
    SCOPED_TRACE("layout_hash edited, CRC redone");
    AlignedBuffer b = TinyBlob();
    PutU64(&b, bo::kLayoutHash, GetU64(b, bo::kLayoutHash) ^ (1ull << 40));
    RecomputeCrc(&b);
    EXPECT_STATUS(Load(b, kTinyConfig), Status::kBlobLayoutMismatch);
  }
  {
    SCOPED_TRACE("layout hash of another configuration");
    BlobSpec spec = TinySpec();
    spec.layout_hash = sharp::testing::LayoutHash(sharp::kAv2ModelConfig);
    EXPECT_STATUS(Load(Serialize(spec), kTinyConfig), Status::kBlobLayoutMismatch);
  }
  {
    SCOPED_TRACE("layout hash of the unbiased variant");
    BlobSpec spec = Av2Spec();
    spec.layout_hash = sharp::testing::LayoutHash(sharp::kAv2UnbiasedModelConfig);
    EXPECT_STATUS(Load(Serialize(spec), sharp::kAv2ModelConfig), Status::kBlobLayoutMismatch);
  }
}

// The layout signature the loader hashes is the doc's text: cross-checked
// with the builder's std::string version, and spot-checked by hand.
TEST(BlobLoader, LayoutSignatureText) {
  const std::string sig = sharp::testing::LayoutSignature(sharp::kAv2ModelConfig);
  EXPECT_EQ(sig.rfind("h_proj.weight:f32:128x5\nh_proj.bias:f32:128\n", 0), 0u);
  EXPECT_NE(sig.find("\nlane_embed.first_conv.0.weight:f32:128x3x1\n"), std::string::npos);
  EXPECT_NE(sig.find("\nscene_interact.inter_blocks.0.id_bias_logit:f32:\n"), std::string::npos);
  EXPECT_NE(sig.find("\ndecoder.loc.2.weight:f32:200x256\n"), std::string::npos);
  const std::string tail = "\nstream_loc.4.bias:f32:200\n";
  ASSERT_GT(sig.size(), tail.size());
  EXPECT_EQ(sig.substr(sig.size() - tail.size()), tail);
  EXPECT_EQ(static_cast<size_t>(std::count(sig.begin(), sig.end(), '\n')),
            EnabledTensorCount(sharp::kAv2ModelConfig));
  EXPECT_EQ(sig.find("new_mode_embed"), std::string::npos);
  EXPECT_EQ(sig.find("consitency_module"), std::string::npos);
  const std::string unbiased = sharp::testing::LayoutSignature(sharp::kAv2UnbiasedModelConfig);
  EXPECT_EQ(unbiased.find("id_bias_logit"), std::string::npos);
  // The valid blobs load, so the loader's incremental hash equals this one's.
  EXPECT_STATUS(Load(Av2Blob(), sharp::kAv2ModelConfig), Status::kOk);
}

// ---- Damage anywhere is caught ------------------------------------------------------
// The CRC trailer after xor-ing byte `pos` of the blob with `delta`, in O(log n)
// (CRC-32 is linear: the change is `delta` at `pos` followed by zeros).
void XorByteKeepingCrc(AlignedBuffer* b, size_t pos, uint8_t delta) {
  namespace d = sharp::testing::constexpr_blob_detail;
  const size_t crc_at = b->size() - 4;
  (*b)[pos] ^= delta;
  const uint32_t patch = d::MultModP(d::XPow8n(crc_at - pos - 1), d::kCrcTable.t[delta]);
  PutU32(b, crc_at, GetU32(*b, crc_at) ^ patch);
}

TEST(BlobChecksums, IncrementalCrcPatchOfTheFlipTest) {
  AlignedBuffer b = TinyBlob();
  for (size_t pos : {size_t{0}, size_t{77}, size_t{5000}, b.size() - 5}) {
    XorByteKeepingCrc(&b, pos, 0xFF);
    EXPECT_EQ(GetU32(b, b.size() - 4), sharp::blob::Crc32(0, b.data(), b.size() - 4));
  }
}

// Every single-byte flip (xor 0xFF) of a valid blob must be rejected.
//
// Phase 1, as stored (CRC not redone): every byte of the header and config
// entries, every 61st byte of the tensor table (61 is prime to the 128-byte
// entry: every field position of an entry is hit ~5 times), every 8191st
// byte of the tensor data, and the last 256 bytes (data, padding, the CRC
// itself). Not every byte: each load CRCs the whole ~0.8 MB blob (~0.5 ms),
// all 0.8 M flips would take minutes, and a single-byte change of the data
// can only be caught by the CRC, which detects every error burst of <= 32 bits.
//
// Phase 2, with the CRC (and for config bytes the config hash) redone, so the
// structural checks must catch the change themselves (any status but kOk and
// kBlobCrcMismatch): every byte of the header except the free-text producer,
// every config byte, every byte of the first two and last two tensor entries,
// and every 37th byte of the table.
TEST(BlobLoader, EverySingleByteFlipIsRejected) {
  const auto t0 = std::chrono::steady_clock::now();
  AlignedBuffer b = TinyBlob();
  const size_t n = b.size();
  const size_t config_begin = 128;
  const size_t table_begin = static_cast<size_t>(GetU64(b, bo::kTableOffset));
  const size_t data_begin = static_cast<size_t>(GetU64(b, bo::kDataOffset));
  const size_t entries = GetU32(b, bo::kTensorCount);
  const size_t table_end = table_begin + 128 * entries;

  std::vector<size_t> phase1;
  for (size_t i = 0; i < table_begin; ++i) phase1.push_back(i);
  for (size_t i = table_begin; i < data_begin; i += 61) phase1.push_back(i);
  for (size_t i = data_begin; i < n - 256; i += 8191) phase1.push_back(i);
  for (size_t i = n - 256; i < n; ++i) phase1.push_back(i);

  std::vector<size_t> phase2;
  for (size_t i = 0; i < table_begin; ++i) {
    if (i >= bo::kProducer && i < bo::kProducer + 32) continue;
    phase2.push_back(i);
  }
  for (size_t i = table_begin; i < table_end; ++i) {
    const size_t entry = (i - table_begin) / 128;
    if (entry < 2 || entry + 2 >= entries || (i - table_begin) % 37 == 0) phase2.push_back(i);
  }

  AllocationCounter counter;
  std::vector<size_t> accepted;  // reserved: no allocation inside the loops unless a flip is accepted
  accepted.reserve(16);
  const uint64_t allocations_before = counter.count();
  WeightBlob w;
  for (size_t at : phase1) {
    b[at] ^= 0xFF;
    if (LoadWeightBlob(b.data(), n, kTinyConfig, &w) == Status::kOk && accepted.size() < 16) {
      accepted.push_back(at);
    }
    b[at] ^= 0xFF;
  }
  const uint64_t hash = GetU64(b, bo::kConfigHash);
  for (size_t at : phase2) {
    XorByteKeepingCrc(&b, at, 0xFF);
    const bool in_config = at >= config_begin && at < table_begin;
    uint64_t new_hash = hash;
    if (in_config) {
      new_hash = sharp::blob::Fnv1a64(sharp::blob::kFnv1a64Offset, b.data() + config_begin,
                                      table_begin - config_begin);
      for (int k = 0; k < 8; ++k) {
        const auto delta = static_cast<uint8_t>((hash ^ new_hash) >> (8 * k));
        if (delta != 0) XorByteKeepingCrc(&b, bo::kConfigHash + k, delta);
      }
    }
    const Status s = LoadWeightBlob(b.data(), n, kTinyConfig, &w);
    if ((s == Status::kOk || s == Status::kBlobCrcMismatch) && accepted.size() < 16) {
      accepted.push_back(at);
    }
    XorByteKeepingCrc(&b, at, 0xFF);
    for (int k = 0; k < 8 && in_config; ++k) {
      const auto delta = static_cast<uint8_t>((hash ^ new_hash) >> (8 * k));
      if (delta != 0) XorByteKeepingCrc(&b, bo::kConfigHash + k, delta);
    }
  }
  const uint64_t allocations = counter.count() - allocations_before;
  ASSERT_STATUS(Load(b, kTinyConfig), Status::kOk);  // restored intact
  EXPECT_TRUE(accepted.empty());
  for (size_t at : accepted) ADD_FAILURE() << "flip at byte " << at << " was not rejected";
  EXPECT_EQ(allocations, 0u) << "the loader allocated on a failure path";
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ info     ] %zu + %zu flips of a %zu-byte blob in %.2f s\n", phase1.size(),
              phase2.size(), n, secs);
}

// Random multi-byte damage of the header, config entries and table with the
// CRC (and usually the config hash) redone: whatever the status, no crash, no
// read outside the blob (run under ASan/UBSan to see it), nothing allocated,
// and a kOk blob only hands out pointers inside it.
TEST(BlobLoader, RandomStructuralDamageWithChecksumsRedone) {
  AlignedBuffer b = TinyBlob();
  const AlignedBuffer& valid = TinyBlob();
  const size_t n = b.size();
  const size_t head = static_cast<size_t>(GetU64(b, bo::kDataOffset));
  const size_t table_begin = static_cast<size_t>(GetU64(b, bo::kTableOffset));
  uint64_t state = 12345;
  auto next = [&state]() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<uint32_t>(state >> 33);
  };
  int ok = 0;
  for (int iter = 0; iter < 1500; ++iter) {
    const int edits = 1 + static_cast<int>(next() % 4);
    for (int k = 0; k < edits; ++k) {
      // Mostly the numeric fields of an entry or of the header.
      size_t at = next() % head;
      if (next() % 2 == 0) at = table_begin + (next() % 329) * 128 + 80 + next() % 48;
      if (at >= head) at %= head;
      const auto delta = static_cast<uint8_t>(1u << (next() % 8));
      XorByteKeepingCrc(&b, at, delta);
    }
    if (next() % 4 != 0) {
      const uint64_t old_hash = GetU64(b, bo::kConfigHash);
      const size_t config_bytes = std::min<size_t>(64 * std::min<uint32_t>(GetU32(b, bo::kConfigCount), 64),
                                                   n - 128);
      const uint64_t new_hash =
          sharp::blob::Fnv1a64(sharp::blob::kFnv1a64Offset, b.data() + 128, config_bytes);
      for (int k = 0; k < 8; ++k) {
        const auto delta = static_cast<uint8_t>((old_hash ^ new_hash) >> (8 * k));
        if (delta != 0) XorByteKeepingCrc(&b, bo::kConfigHash + k, delta);
      }
    }
    WeightBlob w;
    const Status s = Load(b, kTinyConfig, &w);
    if (s == Status::kOk) {
      ++ok;
      for (size_t i = 0; i < kTensorCount; ++i) {
        const auto* p = reinterpret_cast<const uint8_t*>(w.tensor(static_cast<TensorId>(i)));
        if (!sharp::testing::TensorEnabled(i, kTinyConfig)) continue;
        ASSERT_NE(p, nullptr);
        ASSERT_GE(p, b.data() + head);
        ASSERT_LE(p + 4 * w.numel(static_cast<TensorId>(i)), b.data() + n - 4);
      }
    }
    std::memcpy(b.data(), valid.data(), head);  // undo (the data part was never touched)
    PutU32(&b, n - 4, GetU32(valid, n - 4));
  }
  std::printf("[ info     ] %d of 1500 damaged blobs still loaded (producer-only edits)\n", ok);
}

// ---- No heap ---------------------------------------------------------------------------
TEST(BlobLoader, AllocationCounterCounts) {
  // The zero-allocation checks above mean something only if the counter works.
  // (Each pointer escapes: the compiler may elide a new/delete pair otherwise.)
  auto escape = [](void* p) { asm volatile("" : : "r"(p) : "memory"); };
  AllocationCounter counter;
  auto* p = new int(3);
  escape(p);
  auto* q = new double[4];
  escape(q);
  struct alignas(128) Big {
    char c[256];
  };
  auto* r = new Big;
  escape(r);
  auto* s = new (std::nothrow) int(4);
  escape(s);
  auto* t = new (std::align_val_t{256}, std::nothrow) char[10];
  escape(t);
  const uint64_t after_new = counter.count();
  EXPECT_EQ(after_new, 5u);
  EXPECT_GE(counter.bytes(), sizeof(int) * 2 + sizeof(double) * 4 + sizeof(Big));
  EXPECT_EQ(reinterpret_cast<uintptr_t>(r) % 128, 0u);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(t) % 256, 0u);
  const uint64_t deallocations = sharp::testing::TotalDeallocations();
  delete p;
  delete[] q;
  delete r;
  delete s;
  ::operator delete[](t, std::align_val_t{256});
  EXPECT_EQ(sharp::testing::TotalDeallocations() - deallocations, 5u);
  counter.Restart();
  std::vector<int> v(10);
  escape(v.data());
  EXPECT_EQ(counter.count(), 1u);
}

TEST(BlobLoader, NoHeapAllocationOnAnyPath) {
  // Load() checks every call; here explicitly, success and a failure of each
  // stage, on the largest blob.
  AlignedBuffer broken_crc = Av2Blob();
  broken_crc[broken_crc.size() / 3] ^= 1;
  AlignedBuffer broken_layout = Av2Blob();
  PutU64(&broken_layout, bo::kLayoutHash, 1);
  RecomputeCrc(&broken_layout);
  WeightBlob w;
  BlobView view;
  AllocationCounter counter;
  EXPECT_EQ(LoadWeightBlob(Av2Blob().data(), Av2Blob().size(), sharp::kAv2ModelConfig, &w),
            Status::kOk);
  EXPECT_EQ(LoadWeightBlob(broken_crc.data(), broken_crc.size(), sharp::kAv2ModelConfig, &w),
            Status::kBlobCrcMismatch);
  EXPECT_EQ(LoadWeightBlob(broken_layout.data(), broken_layout.size(), sharp::kAv2ModelConfig, &w),
            Status::kBlobLayoutMismatch);
  EXPECT_EQ(LoadWeightBlob(Av2Blob().data(), 100, sharp::kAv2ModelConfig, &w),
            Status::kBlobTruncated);
  EXPECT_EQ(InspectWeightBlob(Av2Blob().data(), Av2Blob().size(), &view), Status::kOk);
  sharp::BlobTensorEntryInfo entry;
  sharp::BlobConfigEntryInfo config;
  EXPECT_EQ(view.TensorEntry(0, &entry), Status::kOk);
  EXPECT_EQ(view.ConfigEntry(0, &config), Status::kOk);
  EXPECT_EQ(counter.count(), 0u);
}

// ---- InspectWeightBlob -------------------------------------------------------------------
TEST(BlobInspect, ReadsHeaderConfigAndTableWithoutAModelConfig) {
  const AlignedBuffer& b = TinyBlob();
  BlobView view;
  ASSERT_STATUS(InspectWeightBlob(b.data(), b.size(), &view), Status::kOk);
  ASSERT_TRUE(view.valid());
  const sharp::BlobHeaderInfo& h = view.header();
  EXPECT_EQ(h.version, 1u);
  EXPECT_EQ(h.config_count, 20u);
  EXPECT_EQ(h.tensor_count, TinySpec().tensors.size());
  EXPECT_EQ(h.file_size, b.size());
  EXPECT_EQ(h.table_offset, 128u + 64u * 20u);
  EXPECT_EQ(h.data_offset % 64, 0u);
  EXPECT_EQ(h.data_offset + h.data_size + 4, h.file_size);
  EXPECT_EQ(h.crc32, GetU32(b, b.size() - 4));
  EXPECT_EQ(h.layout_hash, sharp::testing::LayoutHash(kTinyConfig));
  EXPECT_STREQ(h.producer, "sharp-test blob_builder");

  sharp::BlobConfigEntryInfo c;
  ASSERT_STATUS(view.ConfigEntry(0, &c), Status::kOk);
  EXPECT_STREQ(c.key, "preset");
  EXPECT_EQ(c.type, 3u);
  EXPECT_STREQ(c.string_value, "tiny");
  ASSERT_STATUS(view.ConfigEntry(1, &c), Status::kOk);
  EXPECT_STREQ(c.key, "embed_dim");
  EXPECT_EQ(c.int_value, 8);
  ASSERT_STATUS(view.ConfigEntry(18, &c), Status::kOk);
  EXPECT_STREQ(c.key, "frame_rate");
  EXPECT_EQ(c.float_value, 0.1);
  EXPECT_STATUS(view.ConfigEntry(20, &c), Status::kInvalidArgument);
  EXPECT_STATUS(view.ConfigEntry(0, nullptr), Status::kInvalidArgument);

  for (uint32_t i = 0; i < h.tensor_count; ++i) {
    sharp::BlobTensorEntryInfo t;
    ASSERT_STATUS(view.TensorEntry(i, &t), Status::kOk);
    const auto& spec = TinySpec().tensors[i];
    EXPECT_EQ(t.name, spec.name);
    EXPECT_EQ(t.dtype, 1u);
    EXPECT_EQ(t.ndim, spec.ndim);
    EXPECT_EQ(t.nbytes, 4 * spec.values.size());
    EXPECT_EQ(t.offset % 64, 0u);
  }
  sharp::BlobTensorEntryInfo t;
  EXPECT_STATUS(view.TensorEntry(h.tensor_count, &t), Status::kInvalidArgument);
}

TEST(BlobInspect, ValidatesTheContainerOnly) {
  BlobView view;
  EXPECT_STATUS(InspectWeightBlob(nullptr, 10, &view), Status::kInvalidArgument);
  EXPECT_STATUS(InspectWeightBlob(TinyBlob().data(), TinyBlob().size(), nullptr),
                Status::kInvalidArgument);
  EXPECT_STATUS(InspectWeightBlob(TinyBlob().data(), 127, &view), Status::kBlobTruncated);
  EXPECT_FALSE(view.valid());
  AlignedBuffer b = TinyBlob();
  b[b.size() / 2] ^= 4;
  EXPECT_STATUS(InspectWeightBlob(b.data(), b.size(), &view), Status::kBlobCrcMismatch);
  EXPECT_FALSE(view.valid());
  // A blob for any configuration, and one whose tensors are broken, inspect.
  EXPECT_STATUS(InspectWeightBlob(Av2UnbiasedBlob().data(), Av2UnbiasedBlob().size(), &view),
                Status::kOk);
  b = TinyBlob();
  PutU32(&b, TensorEntry(b, 2) + bo::kTenNdim, 7);
  std::memset(b.data() + TensorEntry(b, 3), 'q', 80);
  RecomputeCrc(&b);
  ASSERT_STATUS(InspectWeightBlob(b.data(), b.size(), &view), Status::kOk);
  sharp::BlobTensorEntryInfo t;
  EXPECT_STATUS(view.TensorEntry(1, &t), Status::kOk);
  EXPECT_STATUS(view.TensorEntry(2, &t), Status::kBlobBadTensorEntry);
  EXPECT_EQ(t.ndim, 7u);
  EXPECT_STATUS(view.TensorEntry(3, &t), Status::kBlobBadTensorEntry);
  EXPECT_EQ(std::string(t.name), std::string(80, 'q'));
}

// ---- Round trip with the Python writer ---------------------------------------------------
// Contract of the fixture (tests/make_test_blobs.sh, in $SHARP_TESTDATA):
//   NAME.bin       the blob codegen/sharp-convert wrote from NAME.ckpt;
//   NAME.expected  for every tensor the blob must hold, in kTensorTable order
//                  (enabled tensors only), its float32 values computed from
//                  the checkpoint independently of the converter (the
//                  BatchNorm-folded convolutions by the folding formula of
//                  docs/blob_format.md), little-endian, row-major,
//                  concatenated with no padding and no header; its size is
//                  4 x the sum of the tensors' numel.
//   rt_seed1 is for kAv2ModelConfig, rt_seed2_unbiased for kAv2UnbiasedModelConfig,
//   rt_ma_seed4 (a multi-agent checkpoint) for kAv2MaModelConfig.
bool ReadFile(const std::string& path, std::vector<uint8_t>* out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  out->assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return true;
}

void ExpectRoundTrip(const std::string& dir, const std::string& name, const ModelConfig& config) {
  SCOPED_TRACE(name);
  std::vector<uint8_t> bin, expected;
  ASSERT_TRUE(ReadFile(dir + "/" + name + ".bin", &bin))
      << dir << "/" << name << ".bin is missing: the make_test_blobs fixture must create it";
  ASSERT_TRUE(ReadFile(dir + "/" + name + ".expected", &expected))
      << dir << "/" << name << ".expected is missing: the make_test_blobs fixture must create it";
  const AlignedBuffer blob(bin.data(), bin.size());  // 64-byte aligned copy
  WeightBlob w;
  ASSERT_STATUS(Load(blob, config, &w), Status::kOk);
  uint64_t total = 0;
  for (size_t i = 0; i < kTensorCount; ++i) total += 4 * w.numel(static_cast<TensorId>(i));
  ASSERT_EQ(expected.size(), total) << name << ".expected has the wrong size";
  size_t at = 0;
  size_t mismatched = 0;
  for (size_t i = 0; i < kTensorCount; ++i) {
    const TensorId id = static_cast<TensorId>(i);
    if (w.tensor(id) == nullptr) continue;
    const size_t bytes = static_cast<size_t>(4 * w.numel(id));
    if (std::memcmp(w.tensor(id), expected.data() + at, bytes) != 0) {
      size_t k = 0;
      while (k + 4 <= bytes && std::memcmp(reinterpret_cast<const uint8_t*>(w.tensor(id)) + k,
                                           expected.data() + at + k, 4) == 0) {
        k += 4;
      }
      float got = 0, want = 0;
      std::memcpy(&got, reinterpret_cast<const uint8_t*>(w.tensor(id)) + k, 4);
      std::memcpy(&want, expected.data() + at + k, 4);
      ADD_FAILURE() << kTensorTable[i].name << " differs first at element " << k / 4 << ": blob "
                    << got << ", expected " << want;
      if (++mismatched >= 10) break;
    }
    at += bytes;
  }
}

TEST(BlobRoundTrip, PythonWriterBlobsHoldTheExpectedTensors) {
  const char* dir = std::getenv("SHARP_TESTDATA");
  ASSERT_NE(dir, nullptr) << "SHARP_TESTDATA is not set: run through ctest (make_test_blobs fixture)";
  ExpectRoundTrip(dir, "rt_seed1", sharp::kAv2ModelConfig);
  ExpectRoundTrip(dir, "rt_seed2_unbiased", sharp::kAv2UnbiasedModelConfig);
  ExpectRoundTrip(dir, "rt_ma_seed4", sharp::kAv2MaModelConfig);
}

TEST(BlobRoundTrip, ConvertedBlobsRefuseTheOtherVariant) {
  const char* dir = std::getenv("SHARP_TESTDATA");
  ASSERT_NE(dir, nullptr) << "SHARP_TESTDATA is not set: run through ctest (make_test_blobs fixture)";
  for (const auto& c : {std::make_pair("rt_seed1", sharp::kAv2MaModelConfig),
                        std::make_pair("rt_ma_seed4", sharp::kAv2ModelConfig)}) {
    SCOPED_TRACE(c.first);
    std::vector<uint8_t> bin;
    ASSERT_TRUE(ReadFile(std::string(dir) + "/" + c.first + ".bin", &bin));
    EXPECT_STATUS(Load(AlignedBuffer(bin.data(), bin.size()), c.second), Status::kBlobVariantMismatch);
  }
}

// The comparison above, on files this test writes itself, so that it is
// known to work (and to fail on a difference) before the fixture exists.
TEST(BlobRoundTrip, ComparisonSelfCheck) {
  const std::string dir = ::testing::TempDir() + "/sharp_blob_selfcheck_" + std::to_string(getpid());
  ASSERT_EQ(mkdir(dir.c_str(), 0700), 0) << dir;
  auto write = [](const std::string& path, const uint8_t* p, size_t n) {
    std::ofstream f(path, std::ios::binary);
    f.write(reinterpret_cast<const char*>(p), static_cast<std::streamsize>(n));
    return static_cast<bool>(f);
  };
  const BlobSpec& spec = TinySpec();
  std::vector<uint8_t> expected = sharp::testing::ExpectedTensorBytes(spec);
  ASSERT_TRUE(write(dir + "/self_rt.bin", TinyBlob().data(), TinyBlob().size()));
  ASSERT_TRUE(write(dir + "/self_rt.expected", expected.data(), expected.size()));
  ExpectRoundTrip(dir, "self_rt", kTinyConfig);
  // One bit off in the last tensor must be reported.
  expected[expected.size() - 3] ^= 0x10;
  ASSERT_TRUE(write(dir + "/self_rt_bad.bin", TinyBlob().data(), TinyBlob().size()));
  ASSERT_TRUE(write(dir + "/self_rt_bad.expected", expected.data(), expected.size()));
  ::testing::TestPartResultArray failures;
  {
    ::testing::ScopedFakeTestPartResultReporter reporter(
        ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &failures);
    ExpectRoundTrip(dir, "self_rt_bad", kTinyConfig);
  }
  ASSERT_EQ(failures.size(), 1);
  EXPECT_NE(std::string(failures.GetTestPartResult(0).message()).find("stream_loc.4.bias"),
            std::string::npos)
      << failures.GetTestPartResult(0).message();
  for (const char* f : {"self_rt.bin", "self_rt.expected", "self_rt_bad.bin", "self_rt_bad.expected"}) {
    std::remove((dir + "/" + f).c_str());
  }
  rmdir(dir.c_str());
}

}  // namespace
