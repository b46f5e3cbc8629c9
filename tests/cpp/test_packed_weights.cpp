// The blob's companion file of packed weight panels (sharp/blob/packed_weights.h,
// codegen/sharp-pack): the loader refuses every kind of broken or mismatched
// file with its status, the panels are exactly what PackWeights makes (so the
// GEMMs read the layout they expect), and Init with it copies nothing and
// allocates nothing. The same for the single-file panel form (sharp-pack
// --single-file), which holds the panels itself and refuses a second source.
// That every panel source gives the same bits is the GoldenBits tests
// (test_sharp_model.cpp, test_multi_agent_model.cpp); the panel form's loader
// checks are test_blob_panel_form.cpp.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "sharp/blob/crc32.h"
#include "sharp/blob/packed_weights.h"
#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/model/multi_agent_model.h"
#include "sharp/model/sharp_model.h"
#include "sharp/model/weights.h"
#include "sharp/ops/gemm.h"
#include "support/alloc_counter.h"
#include "support/fixture_blobs.h"

namespace sharp {
namespace {

using SmallCfg = Av2EngineConfig<16, 48, true, 3>;

#define EXPECT_STATUS(expr, want) EXPECT_STREQ(StatusName(expr), StatusName(want))
#define ASSERT_STATUS(expr, want) ASSERT_STREQ(StatusName(expr), StatusName(want))

// A 64-byte aligned, editable copy of the fixture companion file.
struct Copy {
  explicit Copy(const platform::AlignedFile& f, size_t extra = 0) : bytes(f.size() + extra + 128) {
    size = f.size() + extra;
    std::memcpy(data(), f.data(), f.size());
  }
  uint8_t* data() {
    const uintptr_t p = reinterpret_cast<uintptr_t>(bytes.data());
    return bytes.data() + ((64 - p % 64) % 64);
  }
  void Put32(size_t off, uint32_t v) { std::memcpy(data() + off, &v, 4); }  // the test host is little-endian
  void Put64(size_t off, uint64_t v) { std::memcpy(data() + off, &v, 8); }
  uint32_t Get32(size_t off) { uint32_t v; std::memcpy(&v, data() + off, 4); return v; }
  uint64_t Get64(size_t off) { uint64_t v; std::memcpy(&v, data() + off, 8); return v; }
  // Rewrites the trailer CRC, so a later check is the one that fails.
  void FixCrc() { Put32(size - 4, blob::Crc32(0, data(), size - 4)); }
  Status Load(const WeightBlob& blob, PackedWeights* out) { return LoadPackedWeights(data(), size, blob, out); }
  std::vector<uint8_t> bytes;
  size_t size;
};

struct Fixture {
  const WeightBlob* blob = testing::BiasedFixtureBlob();
  const platform::AlignedFile& file = testing::FixtureFile("rt_seed1.pack");
  bool ok() const { return blob != nullptr && file.size() > 0; }
};
#define REQUIRE_FIXTURE(f) \
  if (!(f).ok()) GTEST_SKIP() << "SHARP_TESTDATA/rt_seed1.bin / .pack not available (make_test_blobs fixture)"

TEST(PackedWeightsTest, LoadsTheFixtureAndRefusesEveryDefect) {
  Fixture f;
  REQUIRE_FIXTURE(f);
  PackedWeights p;
  ASSERT_STATUS(LoadPackedWeights(f.file.data(), f.file.size(), *f.blob, &p), Status::kOk);
  EXPECT_TRUE(p.loaded());
  EXPECT_EQ(p.file_size(), f.file.size());
  EXPECT_GT(p.matrix_count(), 100u);

  EXPECT_STATUS(LoadPackedWeights(nullptr, 0, *f.blob, &p), Status::kInvalidArgument);
  EXPECT_FALSE(p.loaded());
  EXPECT_STATUS(LoadPackedWeights(f.file.data(), f.file.size(), WeightBlob(), &p), Status::kInvalidArgument);
  EXPECT_STATUS(LoadPackedWeights(f.file.data(), f.file.size(), *f.blob, nullptr), Status::kInvalidArgument);
  {  // one byte off the alignment
    std::vector<uint8_t> v(f.file.size() + 128);
    uint8_t* base = v.data() + ((64 - reinterpret_cast<uintptr_t>(v.data()) % 64) % 64) + 1;
    std::memcpy(base, f.file.data(), f.file.size());
    EXPECT_STATUS(LoadPackedWeights(base, f.file.size(), *f.blob, &p), Status::kPackMisaligned);
  }
  EXPECT_STATUS(LoadPackedWeights(f.file.data(), 100, *f.blob, &p), Status::kPackTruncated);
  EXPECT_STATUS(LoadPackedWeights(f.file.data(), f.file.size() - 1, *f.blob, &p), Status::kPackTruncated);
  { Copy c(f.file, 1); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBadHeader); }  // trailing byte
  { Copy c(f.file); c.data()[0] = 'X'; EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBadMagic); }
  { Copy c(f.file); c.Put32(12, 0x0D0C0B0Au); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackWrongEndianness); }
  { Copy c(f.file); c.Put32(12, 0x12345678u); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBadHeader); }
  { Copy c(f.file); c.Put32(8, 2); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackUnsupportedVersion); }
  { Copy c(f.file); c.Put64(40, c.Get64(40) + 64); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBadHeader); }
  { Copy c(f.file); c.Put64(56, ~0ull); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBadHeader); }
  { Copy c(f.file); c.Put32(24, 0xFFFFFFFFu); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBadHeader); }
  {  // one flipped bit in the panels
    Copy c(f.file);
    c.data()[c.Get64(40) + 12345] ^= 0x10;
    EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackCrcMismatch);
  }
  { Copy c(f.file); c.Put32(20, 32); c.FixCrc(); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackPanelMismatch); }
  { Copy c(f.file); c.Put32(64, c.Get32(64) ^ 1); c.FixCrc(); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBlobMismatch); }
  { Copy c(f.file); c.Put64(80, c.Get64(80) ^ 1); c.FixCrc(); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBlobMismatch); }
  // Entries (the first at byte 128): size, alignment, order, name.
  { Copy c(f.file); c.Put64(128 + 96, c.Get64(128 + 96) + 4); c.FixCrc(); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBadEntry); }
  { Copy c(f.file); c.Put64(128 + 88, c.Get64(128 + 88) + 4); c.FixCrc(); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBadEntry); }
  { Copy c(f.file); c.Put64(128 + 104 + 88, c.Get64(128 + 88)); c.FixCrc(); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBadEntry); }
  { Copy c(f.file); std::memset(c.data() + 128, 'a', 80); c.FixCrc(); EXPECT_STATUS(c.Load(*f.blob, &p), Status::kPackBadEntry); }
  EXPECT_FALSE(p.loaded());
}

TEST(PackedWeightsTest, RefusesTheCompanionOfAnotherBlob) {
  Fixture f;
  REQUIRE_FIXTURE(f);
  const WeightBlob* other = testing::UnbiasedFixtureBlob();
  if (other == nullptr) GTEST_SKIP() << "rt_seed2_unbiased.bin not available";
  PackedWeights p;
  EXPECT_STATUS(LoadPackedWeights(f.file.data(), f.file.size(), *other, &p), Status::kPackBlobMismatch);
  const platform::AlignedFile& theirs = testing::FixtureFile("rt_seed2_unbiased.pack");
  ASSERT_GT(theirs.size(), 0u);
  EXPECT_STATUS(LoadPackedWeights(theirs.data(), theirs.size(), *f.blob, &p), Status::kPackBlobMismatch);
  EXPECT_STATUS(LoadPackedWeights(theirs.data(), theirs.size(), *other, &p), Status::kOk);
}

// The companion's panels are PackWeights' bytes (what the kernels read), and
// the attached pointers lie inside the file: nothing was copied.
TEST(PackedWeightsTest, PanelsAreTheKernelLayoutInsideTheFile) {
  Fixture f;
  REQUIRE_FIXTURE(f);
  const PackedWeights* pack = testing::BiasedFixturePack();
  ASSERT_NE(pack, nullptr);
  using Model = SharpModel<SmallCfg>;
  model::SharpWeights w;
  ASSERT_STATUS(model::ResolveSharpWeights(*f.blob, Model::kDims, &w), Status::kOk);
  ASSERT_STATUS(model::AttachPackedSharpWeights(*f.blob, *pack, &w), Status::kOk);
  const ops::LinearWeights checks[] = {w.h_proj, w.lane_embed.first0, w.lane_embed.second0, w.decoder.loc.l2,
                                       w.stream_loc[2], w.target_blocks[0].mlp.fc1};
  const uint8_t* lo = pack->data();
  const uint8_t* hi = lo + pack->file_size();
  for (const ops::LinearWeights& l : checks) {
    const size_t n = ops::PackedWeightFloats(l.out, l.in);
    std::vector<float> expect(n);
    ops::PackWeights(l.out, l.in, l.weight, l.in, expect.data());
    ASSERT_NE(l.packed, nullptr);
    const auto* p = reinterpret_cast<const uint8_t*>(l.packed);
    EXPECT_TRUE(p >= lo && p + n * sizeof(float) <= hi);
    EXPECT_EQ(std::memcmp(l.packed, expect.data(), n * sizeof(float)), 0) << l.out << "x" << l.in;
  }
  const ops::MhaWeights& a = w.decoder.lane_blks[0].attn;
  const int d = SmallCfg::kEmbedDim;
  std::vector<float> expect(ops::PackedWeightFloats(3 * d, d));
  ops::PackWeights(3 * d, d, a.in_proj_weight, d, expect.data());
  EXPECT_EQ(std::memcmp(a.in_proj_packed, expect.data(), expect.size() * sizeof(float)), 0);
}

TEST(PackedWeightsTest, InitWithTheCompanionCopiesAndAllocatesNothing) {
  Fixture f;
  REQUIRE_FIXTURE(f);
  const PackedWeights* pack = testing::BiasedFixturePack();
  ASSERT_NE(pack, nullptr);
  auto engine = std::make_unique<engine::WorldEngine<SmallCfg>>();
  model::WeightPanels panels;
  panels.companion = pack;
  testing::AllocationCounter counter;
  ASSERT_STATUS(engine->Init(*f.blob, panels), Status::kOk);
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(engine->model().packed_weight_floats(), 0u);
  // A companion that did not load is an argument error, not "no panels".
  PackedWeights empty;
  panels.companion = &empty;
  EXPECT_STATUS(engine->Init(*f.blob, panels), Status::kInvalidArgument);
  EXPECT_FALSE(engine->initialized());
}

TEST(PackedWeightsTest, AMatrixMissingFromTheCompanionIsRefusedAtInit) {
  Fixture f;
  REQUIRE_FIXTURE(f);
  Copy c(f.file);
  // Rename the entry of h_proj.weight: the file still loads, the model lacks a matrix.
  bool renamed = false;
  for (uint32_t i = 0; i < c.Get32(24); ++i) {
    char* name = reinterpret_cast<char*>(c.data() + 128 + 104 * i);
    if (std::strcmp(name, "h_proj.weight") == 0) {
      name[0] = 'x';
      renamed = true;
    }
  }
  ASSERT_TRUE(renamed);
  c.FixCrc();
  PackedWeights p;
  ASSERT_STATUS(c.Load(*f.blob, &p), Status::kOk);
  auto model = std::make_unique<SharpModel<SmallCfg>>();
  model::WeightPanels panels;
  panels.companion = &p;
  EXPECT_STATUS(model->Init(*f.blob, panels), Status::kPackTensorMissing);
  EXPECT_FALSE(model->initialized());
  model::WeightPanels small;
  auto buffer = std::make_unique<model::PanelBuffer<SharpModel<SmallCfg>>>();
  small.buffer = buffer->floats;
  small.buffer_floats = SharpModel<SmallCfg>::kPackedWeightFloats - 1;
  EXPECT_STATUS(model->Init(*f.blob, small), Status::kPackBufferTooSmall);
  small.buffer = nullptr;
  EXPECT_STATUS(model->Init(*f.blob, small), Status::kPackBufferTooSmall);
  EXPECT_STATUS(model->Init(*f.blob, buffer->panels()), Status::kOk);
  EXPECT_EQ(model->packed_weight_floats(), SharpModel<SmallCfg>::kPackedWeightFloats);
}

// ---------------------------------------------------------------- the single file
// Its panels are PackWeights' bytes of the blob's matrices (so the companion's
// too), every other tensor is the blob's, bit for bit; it holds each weight once.
TEST(SingleFileTest, HoldsTheBlobsTensorsAndTheCompanionsPanels) {
  Fixture f;
  REQUIRE_FIXTURE(f);
  const WeightBlob* single = testing::BiasedFixtureSingleFile();
  ASSERT_NE(single, nullptr) << "rt_seed1.single.bin (make_test_blobs) missing or refused";
  const PackedWeights* pack = testing::BiasedFixturePack();
  ASSERT_NE(pack, nullptr);
  EXPECT_TRUE(single->panel_form());
  EXPECT_FALSE(f.blob->panel_form());
  EXPECT_EQ(single->tensor_count(), f.blob->tensor_count());
  size_t matrices = 0;
  for (size_t i = 0; i < blob::kTensorCount; ++i) {
    const auto id = static_cast<blob::TensorId>(i);
    SCOPED_TRACE(blob::kTensorTable[i].name);
    const float* raw = f.blob->tensor(id);
    ASSERT_EQ(single->numel(id), f.blob->numel(id));
    if (raw == nullptr) continue;
    if (!blob::kTensorTable[i].gemm) {
      EXPECT_EQ(std::memcmp(single->tensor(id), raw, 4 * f.blob->numel(id)), 0);
      continue;
    }
    const TensorShape shape = f.blob->shape(id);
    const int n = static_cast<int>(shape.dims[0]), k = static_cast<int>(shape.numel() / shape.dims[0]);
    std::vector<float> expect(ops::PackedWeightFloats(n, k));
    ops::PackWeights(n, k, raw, k, expect.data());
    ASSERT_EQ(single->tensor(id), nullptr);
    ASSERT_NE(single->panels(id), nullptr);
    EXPECT_EQ(std::memcmp(single->panels(id), expect.data(), expect.size() * sizeof(float)), 0);
    EXPECT_EQ(std::memcmp(pack->Find(blob::kTensorTable[i].name, n, k), expect.data(), expect.size() * 4), 0);
    ++matrices;
  }
  EXPECT_EQ(matrices, 108u);  // the 111 of the companion less three embedding tables
  EXPECT_LT(single->file_size(), f.blob->file_size() + f.blob->file_size() / 50);  // padding < 2 %
}

// The engines point at the file's panels: nothing copied, nothing allocated,
// and the weights' pointers lie inside the file.
TEST(SingleFileTest, InitPointsIntoTheFileAndAllocatesNothing) {
  const WeightBlob* single = testing::BiasedFixtureSingleFile();
  if (single == nullptr) GTEST_SKIP() << "SHARP_TESTDATA/rt_seed1.single.bin not available";
  auto engine = std::make_unique<engine::WorldEngine<SmallCfg>>();
  {
    testing::AllocationCounter counter;
    ASSERT_STATUS(engine->Init(*single), Status::kOk);
    EXPECT_EQ(counter.count(), 0u);
  }
  EXPECT_EQ(engine->model().packed_weight_floats(), 0u);
  model::SharpWeights w;
  ASSERT_STATUS(model::ResolveSharpWeights(*single, SharpModel<SmallCfg>::kDims, &w), Status::kOk);
  const uint8_t* lo = single->data();
  const uint8_t* hi = lo + single->file_size();
  for (const ops::LinearWeights& l : {w.h_proj, w.lane_embed.first3, w.lane_embed.second0, w.decoder.pi.l2}) {
    EXPECT_EQ(l.weight, nullptr);  // no torch-layout copy in this form
    const auto* p = reinterpret_cast<const uint8_t*>(l.packed);
    EXPECT_TRUE(p >= lo && p + ops::PackedWeightFloats(l.out, l.in) * sizeof(float) <= hi);
  }
  EXPECT_EQ(w.blocks[0].attn.in_proj_weight, nullptr);
  EXPECT_NE(w.blocks[0].attn.in_proj_packed, nullptr);
}

// A companion or a packing buffer beside the single file is a deployment
// mistake: kBlobPanelForm, before anything else, and nothing initialised.
TEST(SingleFileTest, RefusesASecondPanelSource) {
  Fixture f;
  REQUIRE_FIXTURE(f);
  const WeightBlob* single = testing::BiasedFixtureSingleFile();
  ASSERT_NE(single, nullptr);
  PackedWeights p;
  EXPECT_STATUS(LoadPackedWeights(f.file.data(), f.file.size(), *single, &p), Status::kBlobPanelForm);
  EXPECT_FALSE(p.loaded());
  auto model = std::make_unique<SharpModel<SmallCfg>>();
  auto buffer = std::make_unique<model::PanelBuffer<SharpModel<SmallCfg>>>();
  EXPECT_STATUS(model->Init(*single, model::WeightPanels{testing::BiasedFixturePack(), nullptr, 0}),
                Status::kBlobPanelForm);
  EXPECT_STATUS(model->Init(*single, buffer->panels()), Status::kBlobPanelForm);
  EXPECT_FALSE(model->initialized());
  auto engine = std::make_unique<engine::WorldEngine<SmallCfg>>();
  EXPECT_STATUS(engine->Init(*single, buffer->panels()), Status::kBlobPanelForm);
  EXPECT_FALSE(engine->initialized());
  EXPECT_STATUS(model->Init(*single), Status::kOk);
}

TEST(SingleFileTest, MultiAgentEngineReadsItAndRefusesASecondSource) {
  const WeightBlob* single = testing::FixtureSingleFile("rt_ma_seed4.single.bin", kAv2MaModelConfig);
  if (single == nullptr) GTEST_SKIP() << "SHARP_TESTDATA/rt_ma_seed4.single.bin not available";
  using MaCfg = Av2MaEngineConfig<16, 48, 4>;
  auto engine = std::make_unique<engine::MultiAgentWorldEngine<MaCfg>>();
  auto buffer = std::make_unique<model::PanelBuffer<MultiAgentModel<MaCfg>>>();
  EXPECT_STATUS(engine->Init(*single, buffer->panels()), Status::kBlobPanelForm);
  model::WeightPanels tiny;  // too small a buffer is still the form's mistake first
  tiny.buffer = buffer->floats;
  tiny.buffer_floats = 1;
  EXPECT_STATUS(engine->Init(*single, tiny), Status::kBlobPanelForm);
  testing::AllocationCounter counter;
  EXPECT_STATUS(engine->Init(*single), Status::kOk);
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(engine->model().packed_weight_floats(), 0u);
  // The single-agent engine is told the variant, as with the plain blob.
  auto sa = std::make_unique<SharpModel<SmallCfg>>();
  EXPECT_STATUS(sa->Init(*single), Status::kBlobVariantMismatch);
}

}  // namespace
}  // namespace sharp
