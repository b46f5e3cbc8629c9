// SharpModel (sharp/model/sharp_model.h): Init, input validation without side
// effects, determinism, zero heap after Init, stream handling and the memory
// it keeps. Parity with the PyTorch model is checked by the tensor-replay
// harness (tests/python/test_engine_parity.py); here the engine is checked
// against its own contract on the random test checkpoints
// ($SHARP_TESTDATA/rt_seed1.bin biased, rt_seed2_unbiased.bin).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sharp/blob/blob_loader.h"
#include "sharp/engine_config.h"
#include "sharp/model/model_io.h"
#include "sharp/model/sharp_model.h"
#include "sharp/model/step_trace.h"
#include "sharp/model/stream_state.h"
#include "sharp/ops/float_math.h"
#include "sharp/ops/gemm.h"
#include "support/alloc_counter.h"
#include "support/fixture_blobs.h"

namespace sharp {
namespace {

using SmallCfg = Av2EngineConfig<16, 48, true, 3>;
using SmallUnbiasedCfg = Av2EngineConfig<16, 48, false, 1>;
using FullCfg = Av2Default;

// ---------------------------------------------------------------- blobs
const WeightBlob* BiasedBlob() { return testing::BiasedFixtureBlob(); }
const WeightBlob* UnbiasedBlob() { return testing::UnbiasedFixtureBlob(); }

#define REQUIRE_BLOB(ptr) SHARP_REQUIRE_FIXTURE_BLOB(ptr)

// ---------------------------------------------------------------- scenes
// A synthetic stream in model-input space: a pool of agents that appear and
// disappear (ids persist), lanes that enter and leave, partial histories, a
// focal heading that wraps around +-pi, padding rows at the end.
template <class Cfg>
void MakeScene(uint32_t seed, int step, int agent_rows, int lane_rows, ModelInput<Cfg>* in) {
  constexpr int T = Cfg::kHistorySteps, P = Cfg::kLanePoints;
  std::memset(static_cast<void*>(in), 0, sizeof(*in));
  // mt19937's sequence is fixed by the standard; the distributions and libm are
  // not, so values are made from raw draws and our own sin/cos.
  std::mt19937 rng(seed * 1000003u + static_cast<uint32_t>(step));
  auto u = [&rng](std::mt19937&) { return static_cast<float>(rng() >> 8) * (2.0f / 16777216.0f) - 1.0f; };
  in->num_agents = agent_rows;
  in->num_lanes = lane_rows;
  // Agents: the focal (id 17) then pool members present at this step.
  int r = 0;
  for (int id = 0; id < 400 && r < agent_rows; ++id) {
    const bool focal = r == 0;
    const int64_t agent_id = focal ? 17 : 1000 + id * 13;
    if (!focal && ((id * 7 + step * 3) % 5 == 0)) continue;  // absent at this step
    if (!focal && r >= agent_rows - 1 && agent_rows > 2) break;  // leave one padding row
    in->x_key_valid_mask[r] = true;
    const int first = focal ? 0 : (id + step) % 4;
    for (int t = 0; t < T; ++t) {
      const bool valid = t >= first && !(t == 5 && id % 6 == 1);
      in->x_valid_mask[r][t] = valid;
      const bool both = valid && t > 0 && in->x_valid_mask[r][t - 1];
      in->x_positions_diff[r][t][0] = both ? 1.2f + 0.3f * u(rng) : 0.0f;
      in->x_positions_diff[r][t][1] = both ? 0.2f * u(rng) : 0.0f;
      in->x_velocity_diff[r][t] = both ? 0.3f * u(rng) : 0.0f;
      in->x_angles[r][t] = valid ? 3.0f * u(rng) : 0.0f;
    }
    in->x_centers[r][0] = focal ? 0.0f : 40.0f * u(rng);
    in->x_centers[r][1] = focal ? 0.0f : 40.0f * u(rng);
    if (focal) in->x_angles[r][T - 1] = 0.0f;
    in->x_type[r] = static_cast<int32_t>(id % Cfg::kActorTypes);
    in->agent_ids[r] = agent_id;
    if (focal) id = -1;  // pool starts after the focal
    ++r;
  }
  int l = 0;
  for (int id = 0; id < 2000 && l < lane_rows; ++id) {
    if ((id + step) % 7 == 0) continue;
    if (l >= lane_rows - 1 && lane_rows > 2) break;  // one padding row
    in->lane_key_valid_mask[l] = true;
    const float cx = 60.0f * u(rng), cy = 60.0f * u(rng), a = 3.1f * u(rng);
    float sa, ca;
    ops::SinCosF(a, &sa, &ca);
    for (int p = 0; p < P; ++p) {
      const bool valid = !(id % 9 == 4 && p < 5);
      in->lane_valid_mask[l][p] = valid;
      in->lane_positions[l][p][0] = valid ? cx + (p - 9.5f) * 1.5f * ca : 0.0f;
      in->lane_positions[l][p][1] = valid ? cy + (p - 9.5f) * 1.5f * sa : 0.0f;
    }
    in->lane_centers[l][0] = cx;
    in->lane_centers[l][1] = cy;
    in->lane_angles[l] = a;
    in->lane_ids[l] = 0.37f * static_cast<float>(id) + 0.5f;
    ++l;
  }
  for (; l < lane_rows; ++l) in->lane_ids[l] = 0.2345f;  // collate padding value
  const float theta = std::fmod(2.9f + 0.17f * static_cast<float>(step), 6.2831853f) - 3.1415927f;  // fmod is exact
  in->origin[0] = 3000.0f + 5.0f * static_cast<float>(step);
  in->origin[1] = -800.0f + 1.0f * static_cast<float>(step);
  in->theta = theta;
  in->timestamp = static_cast<float>(step) * 0.1f;
}

template <class Cfg>
struct Harness {
  std::unique_ptr<SharpModel<Cfg>> model = std::make_unique<SharpModel<Cfg>>();
  std::unique_ptr<ModelInput<Cfg>> in = std::make_unique<ModelInput<Cfg>>();
  std::unique_ptr<ModelOutput<Cfg>> out = std::make_unique<ModelOutput<Cfg>>();
};

// Status comparisons that print names (and accept << messages).
#define EXPECT_STATUS(expr, want) EXPECT_STREQ(StatusName(expr), StatusName(want))
#define ASSERT_STATUS(expr, want) ASSERT_STREQ(StatusName(expr), StatusName(want))

template <class T>
bool SameBytes(const T& a, const T& b) {
  return std::memcmp(static_cast<const void*>(&a), static_cast<const void*>(&b), sizeof(T)) == 0;
}

// ---------------------------------------------------------------- Init
TEST(EngineInitTest, RefusesStepBeforeInit) {
  Harness<SmallCfg> h;
  EXPECT_FALSE(h.model->initialized());
  MakeScene(1, 10, 8, 20, h.in.get());
  EXPECT_STATUS(h.model->Step(0, *h.in, h.out.get()), Status::kStepNotInitialized);
  EXPECT_STATUS(h.model->Init(WeightBlob()), Status::kInvalidArgument);
  EXPECT_FALSE(h.model->initialized());
}

TEST(EngineInitTest, BiasedInteractionMustMatchTheBlob) {
  const WeightBlob* biased = BiasedBlob();
  const WeightBlob* unbiased = UnbiasedBlob();
  REQUIRE_BLOB(biased);
  REQUIRE_BLOB(unbiased);
  Harness<SmallCfg> b;
  Harness<SmallUnbiasedCfg> u;
  EXPECT_STATUS(b.model->Init(*unbiased), Status::kBlobTensorMissing);
  EXPECT_FALSE(b.model->initialized());
  EXPECT_STATUS(u.model->Init(*biased), Status::kBlobConfigMismatch);
  EXPECT_STATUS(b.model->Init(*biased), Status::kOk);
  EXPECT_STATUS(u.model->Init(*unbiased), Status::kOk);
  EXPECT_TRUE(b.model->initialized());
}

// ---------------------------------------------------------------- validation
TEST(EngineStepTest, RejectedStepsChangeNothing) {
  const WeightBlob* blob = BiasedBlob();
  REQUIRE_BLOB(blob);
  Harness<SmallCfg> h;
  ASSERT_STATUS(h.model->Init(*blob), Status::kOk);
  for (int step = 10; step <= 20; step += 10) {
    MakeScene(2, step, 10, 30, h.in.get());
    ASSERT_STATUS(h.model->Step(1, *h.in, h.out.get()), Status::kOk);
  }
  MakeScene(2, 30, 10, 30, h.in.get());
  const ModelInput<SmallCfg> good = *h.in;
  const StreamState<SmallCfg> state_before = *h.model->stream_state(1);
  const ModelOutput<SmallCfg> out_before = *h.out;
  ASSERT_TRUE(state_before.has_previous);

  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  struct Mutation {
    const char* what;
    std::function<void(ModelInput<SmallCfg>&)> apply;
    Status expected;
  };
  const std::vector<Mutation> mutations = {
      {"no agents", [](auto& in) { in.num_agents = 0; }, Status::kStepBadAgentCount},
      {"too many agents", [](auto& in) { in.num_agents = SmallCfg::kMaxAgents + 1; }, Status::kStepBadAgentCount},
      {"no lane rows", [](auto& in) { in.num_lanes = 0; }, Status::kStepBadLaneCount},
      {"too many lanes", [](auto& in) { in.num_lanes = SmallCfg::kMaxLanes + 1; }, Status::kStepBadLaneCount},
      {"focal padding", [](auto& in) { in.x_key_valid_mask[0] = false; }, Status::kStepFocalAgentInvalid},
      {"no valid lane",
       [](auto& in) {
         for (int l = 0; l < in.num_lanes; ++l) in.lane_key_valid_mask[l] = false;
       },
       Status::kStepNoValidLane},
      {"agent without valid step",
       [](auto& in) {
         for (int t = 0; t < SmallCfg::kHistorySteps; ++t) in.x_valid_mask[3][t] = false;
       },
       Status::kStepAgentWithoutValidStep},
      {"type out of range", [](auto& in) { in.x_type[2] = SmallCfg::kActorTypes; }, Status::kStepBadAgentType},
      {"negative type", [](auto& in) { in.x_type[1] = -1; }, Status::kStepBadAgentType},
      {"NaN position diff", [nan](auto& in) { in.x_positions_diff[2][0][1] = nan; }, Status::kStepNonFiniteInput},
      {"inf speed diff", [inf](auto& in) { in.x_velocity_diff[1][4] = inf; }, Status::kStepNonFiniteInput},
      {"NaN agent center", [nan](auto& in) { in.x_centers[4][0] = nan; }, Status::kStepNonFiniteInput},
      {"NaN heading", [nan](auto& in) { in.x_angles[1][SmallCfg::kHistorySteps - 1] = nan; },
       Status::kStepNonFiniteInput},
      {"NaN lane point (invalid point too)", [nan](auto& in) { in.lane_positions[3][0][0] = nan; },
       Status::kStepNonFiniteInput},
      {"inf lane center", [inf](auto& in) { in.lane_centers[2][1] = -inf; }, Status::kStepNonFiniteInput},
      {"NaN lane angle", [nan](auto& in) { in.lane_angles[0] = nan; }, Status::kStepNonFiniteInput},
      {"NaN lane id", [nan](auto& in) { in.lane_ids[5] = nan; }, Status::kStepNonFiniteInput},
      {"NaN origin", [nan](auto& in) { in.origin[1] = nan; }, Status::kStepNonFiniteInput},
      {"NaN theta", [nan](auto& in) { in.theta = nan; }, Status::kStepNonFiniteInput},
      {"NaN timestamp", [nan](auto& in) { in.timestamp = nan; }, Status::kStepNonFiniteInput},
      {"same timestamp", [](auto& in) { in.timestamp = 2.0f; }, Status::kStepTimestampNotIncreasing},
      {"earlier timestamp", [](auto& in) { in.timestamp = 1.5f; }, Status::kStepTimestampNotIncreasing},
      {"gap past the horizon", [](auto& in) { in.timestamp = 2.0f + 10.2f; }, Status::kStepTimestampGapTooLarge},
  };
  for (const Mutation& m : mutations) {
    ModelInput<SmallCfg> bad = good;
    m.apply(bad);
    EXPECT_STATUS(h.model->Step(1, bad, h.out.get()), m.expected) << m.what;
    EXPECT_TRUE(SameBytes(*h.model->stream_state(1), state_before)) << m.what;
    EXPECT_TRUE(SameBytes(*h.out, out_before)) << m.what;
  }
  EXPECT_STATUS(h.model->Step(-1, good, h.out.get()), Status::kStepBadStream);
  EXPECT_STATUS(h.model->Step(SmallCfg::kMaxStreams, good, h.out.get()), Status::kStepBadStream);
  EXPECT_STATUS(h.model->Step(1, good, nullptr), Status::kInvalidArgument);
  EXPECT_TRUE(SameBytes(*h.model->stream_state(1), state_before));
  EXPECT_EQ(h.model->stream_state(-1), nullptr);
  EXPECT_EQ(h.model->stream_state(SmallCfg::kMaxStreams), nullptr);

  // NaN where the model does not read (padding rows, the unused x_angles steps) is fine.
  ModelInput<SmallCfg> ok = good;
  ok.x_positions_diff[SmallCfg::kMaxAgents - 1][0][0] = nan;
  ok.x_angles[0][0] = nan;
  ok.lane_positions[ok.num_lanes - 1][0][0] = nan;  // the padding row
  EXPECT_STATUS(h.model->Step(1, ok, h.out.get()), Status::kOk);
}

TEST(EngineStepTest, GapAtTheHorizonAndResetAfterATooLongGap) {
  const WeightBlob* blob = BiasedBlob();
  REQUIRE_BLOB(blob);
  Harness<SmallCfg> h;
  ASSERT_STATUS(h.model->Init(*blob), Status::kOk);
  MakeScene(3, 10, 9, 25, h.in.get());
  ASSERT_STATUS(h.model->Step(0, *h.in, h.out.get()), Status::kOk);
  MakeScene(3, 30, 9, 25, h.in.get());  // 2 s gap: relay index 19
  ASSERT_STATUS(h.model->Step(0, *h.in, h.out.get()), Status::kOk);
  MakeScene(3, 130, 9, 25, h.in.get());  // 10 s: relay index 99, the last predicted point
  ASSERT_STATUS(h.model->Step(0, *h.in, h.out.get()), Status::kOk);
  MakeScene(3, 232, 9, 25, h.in.get());  // 10.2 s: past the horizon
  EXPECT_STATUS(h.model->Step(0, *h.in, h.out.get()), Status::kStepTimestampGapTooLarge);
  h.model->ResetStream(0);
  EXPECT_FALSE(h.model->stream_state(0)->has_previous);
  EXPECT_STATUS(h.model->Step(0, *h.in, h.out.get()), Status::kOk);
}

// ---------------------------------------------------------------- determinism
template <class Cfg>
void RunStream(SharpModel<Cfg>* model, int stream, uint32_t seed, int agents, int lanes, int steps,
               std::vector<ModelOutput<Cfg>>* outs) {
  auto in = std::make_unique<ModelInput<Cfg>>();
  for (int s = 0; s < steps; ++s) {
    const int step = 10 + 10 * s + (s >= 3 ? 10 : 0);  // one 2 s gap
    MakeScene(seed, step, agents, lanes, in.get());
    outs->emplace_back();
    ASSERT_STATUS(model->Step(stream, *in, &outs->back()), Status::kOk) << "step " << s;
  }
}

TEST(EngineDeterminismTest, SameInputsSameBits) {
  const WeightBlob* blob = BiasedBlob();
  REQUIRE_BLOB(blob);
  auto a = std::make_unique<SharpModel<SmallCfg>>();
  auto b = std::make_unique<SharpModel<SmallCfg>>();
  ASSERT_STATUS(a->Init(*blob), Status::kOk);
  ASSERT_STATUS(b->Init(*blob), Status::kOk);
  std::vector<ModelOutput<SmallCfg>> oa, ob, oc;
  RunStream(a.get(), 0, 4, 14, 40, 6, &oa);
  RunStream(b.get(), 2, 4, 14, 40, 6, &ob);
  ASSERT_EQ(oa.size(), ob.size());
  for (size_t i = 0; i < oa.size(); ++i) EXPECT_TRUE(SameBytes(oa[i], ob[i])) << "step " << i;
  EXPECT_TRUE(SameBytes(*a->stream_state(0), *b->stream_state(2)));
  // The same model again after a reset.
  a->ResetStream(0);
  RunStream(a.get(), 0, 4, 14, 40, 6, &oc);
  for (size_t i = 0; i < oa.size(); ++i) EXPECT_TRUE(SameBytes(oa[i], oc[i])) << "step " << i;
}

TEST(EngineDeterminismTest, StreamsAreIndependent) {
  const WeightBlob* blob = BiasedBlob();
  REQUIRE_BLOB(blob);
  auto shared = std::make_unique<SharpModel<SmallCfg>>();
  auto alone = std::make_unique<SharpModel<SmallCfg>>();
  ASSERT_STATUS(shared->Init(*blob), Status::kOk);
  ASSERT_STATUS(alone->Init(*blob), Status::kOk);
  auto in = std::make_unique<ModelInput<SmallCfg>>();
  auto out = std::make_unique<ModelOutput<SmallCfg>>();
  std::vector<ModelOutput<SmallCfg>> interleaved, separate;
  for (int s = 0; s < 4; ++s) {
    MakeScene(5, 10 + 10 * s, 12, 30, in.get());
    ASSERT_STATUS(shared->Step(0, *in, out.get()), Status::kOk);
    interleaved.push_back(*out);
    MakeScene(6, 50 + 5 * s, 7, 44, in.get());  // another focal agent on stream 1
    ASSERT_STATUS(shared->Step(1, *in, out.get()), Status::kOk);
  }
  for (int s = 0; s < 4; ++s) {
    MakeScene(5, 10 + 10 * s, 12, 30, in.get());
    ASSERT_STATUS(alone->Step(2, *in, out.get()), Status::kOk);
    separate.push_back(*out);
  }
  for (size_t i = 0; i < interleaved.size(); ++i) EXPECT_TRUE(SameBytes(interleaved[i], separate[i])) << i;
}

uint64_t Fnv1a(const void* data, size_t n, uint64_t h = 1469598103934665603ull) {
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

// The engine's arithmetic is a fixed sequence of IEEE-754 float operations
// (own elementary functions, fixed-order GEMMs), so its bits depend only on
// the kind of GEMM step the active kernel set runs (sharp/ops/kernel_set.h,
// docs/determinism.md): fused multiply-add in the AVX2+FMA and AVX-512 sets,
// multiply then add in the SSE2 set. Each set has its golden hash, checked for
// every set this CPU runs (any optimization level, any build flags). A
// deliberate numeric change must update the values (the test skips when the
// fixture blob changed).
TEST(EngineDeterminismTest, GoldenBits) {
  const WeightBlob* blob = BiasedBlob();
  REQUIRE_BLOB(blob);
  constexpr uint32_t kBlobCrc = 0xcc1a3c49u;  // rt_seed1.bin the hashes were recorded with
  constexpr uint64_t kGoldenPortable = 0x71a2e49e3c563cf0ull;  // multiply then add (SSE2 set)
  constexpr uint64_t kGoldenFma = 0x15a831c0f5da8fa8ull;       // fused multiply-add (AVX2+FMA, AVX-512, NEON+FMA)
  // Per kernel set (sharp/ops/kernel_set.h order): the portable set has one
  // hash on x86-64 (SSE2), AArch64 and armhf (generic); the FMA sets share one
  // on x86-64 and AArch64 (.ci/cross.sh runs this test under qemu).
  constexpr uint64_t kGolden[ops::kKernelSetCount] = {kGoldenPortable, kGoldenFma, kGoldenFma, kGoldenFma};
  // The same bits whichever way the weight panels come (model::WeightPanels):
  // the companion file (codegen/sharp-pack), an Init-packed buffer, none; and
  // from the single-file panel form (sharp-pack --single-file), which holds them.
  const PackedWeights* pack = testing::BiasedFixturePack();
  ASSERT_NE(pack, nullptr) << "rt_seed1.pack (make_test_blobs) missing or refused";
  const WeightBlob* single = testing::BiasedFixtureSingleFile();
  ASSERT_NE(single, nullptr) << "rt_seed1.single.bin (make_test_blobs) missing or refused";
  auto buffer = std::make_unique<model::PanelBuffer<SharpModel<SmallCfg>>>();
  const model::WeightPanels panel_sources[4] = {model::WeightPanels{pack, nullptr, 0}, buffer->panels(),
                                                model::WeightPanels(), model::WeightPanels()};
  const WeightBlob* blobs[4] = {blob, blob, blob, single};
  const char* names[4] = {"companion", "buffer", "no panels", "single file"};
  const ops::KernelSet active = ops::ActiveKernelSet();
  for (int set = 0; set < ops::kKernelSetCount; ++set) {
   for (int source = 0; source < 4; ++source) {
    if (!ops::UseKernelSet(static_cast<ops::KernelSet>(set))) continue;
    SCOPED_TRACE(ops::GemmIsaName());
    SCOPED_TRACE(names[source]);
    Harness<SmallCfg> h;
    ASSERT_STATUS(h.model->Init(*blobs[source], panel_sources[source]), Status::kOk);
    uint64_t hash = Fnv1a(nullptr, 0);
    for (int step : {10, 20, 40}) {
      MakeScene(11, step, 13, 41, h.in.get());
      ASSERT_STATUS(h.model->Step(0, *h.in, h.out.get()), Status::kOk);
      hash = Fnv1a(h.out->y_hat, sizeof h.out->y_hat, hash);
      hash = Fnv1a(h.out->pi, sizeof h.out->pi, hash);
      hash = Fnv1a(h.out->y_hat_others, sizeof h.out->y_hat_others, hash);
    }
    hash = Fnv1a(h.model->stream_state(0), sizeof(StreamState<SmallCfg>), hash);
    if (blob->header().crc32 != kBlobCrc) {
      ASSERT_TRUE(ops::UseKernelSet(active));
      GTEST_SKIP() << "fixture blob changed (crc " << std::hex << blob->header().crc32 << "); outputs hash 0x" << hash;
    }
    EXPECT_EQ(hash, kGolden[set]) << std::hex << "0x" << hash;
   }
  }
  ASSERT_TRUE(ops::UseKernelSet(active));
}

// A CPU without the library's kernel set (a fixed-set certification build on
// an older CPU) is refused at Init with a status; no op runs, so none traps.
// Simulated by hiding the active set from the dispatcher's view of the CPU.
TEST(EngineInitTest, RefusesACpuWithoutTheKernelSet) {
  const WeightBlob* blob = BiasedBlob();
  REQUIRE_BLOB(blob);
  const ops::KernelSet active = ops::ActiveKernelSet();
  ASSERT_TRUE(ops::KernelSetRunnable());
  Harness<SmallCfg> h;
  ops::HideKernelSetsForTesting(1u << static_cast<unsigned>(active));
  EXPECT_FALSE(ops::KernelSetRunnable());
  EXPECT_STATUS(h.model->Init(*blob), Status::kKernelSetUnsupported);
  EXPECT_FALSE(h.model->initialized());
  MakeScene(11, 10, 13, 41, h.in.get());
  EXPECT_STATUS(h.model->Step(0, *h.in, h.out.get()), Status::kStepNotInitialized);
  EXPECT_FALSE(ops::UseKernelSet(active));  // a hidden set cannot be chosen either
  ops::HideKernelSetsForTesting(0);
  EXPECT_TRUE(ops::KernelSetRunnable());
  EXPECT_STATUS(h.model->Init(*blob), Status::kOk);
  EXPECT_STREQ(StatusName(Status::kKernelSetUnsupported), "kKernelSetUnsupported");
}

// ---------------------------------------------------------------- memory and heap
TEST(EngineHeapTest, NoAllocationAfterInitAtFullCapacity) {
  const WeightBlob* blob = BiasedBlob();
  REQUIRE_BLOB(blob);
  Harness<FullCfg> h;
  auto trace = std::make_unique<StepTrace<FullCfg>>();
  ASSERT_STATUS(h.model->Init(*blob), Status::kOk);
  // Inputs prepared before counting (MakeScene itself does not allocate, but be explicit).
  std::vector<std::unique_ptr<ModelInput<FullCfg>>> inputs;
  const int sizes[][2] = {{64, 256}, {64, 256}, {5, 9}, {40, 180}, {64, 256}, {2, 2}, {33, 256}, {64, 100},
                          {64, 256}, {12, 256}, {64, 256}, {1, 1}};
  int step = 10;
  for (const auto& sz : sizes) {
    inputs.push_back(std::make_unique<ModelInput<FullCfg>>());
    MakeScene(7, step, sz[0], sz[1], inputs.back().get());
    step += inputs.size() == 6 ? 20 : 10;
  }
  {
    testing::AllocationCounter probe;  // the instrument sees operator new
    int* volatile p = new int(1);  // volatile: the new/delete pair cannot be elided
    delete p;
    ASSERT_EQ(probe.count(), 1u);
  }
  testing::AllocationCounter counter;
  for (size_t i = 0; i < inputs.size(); ++i) {
    ASSERT_STATUS(h.model->Step(0, *inputs[i], h.out.get(), i % 4 == 1 ? trace.get() : nullptr), Status::kOk) << i;
  }
  h.model->ResetStream(0);
  ASSERT_STATUS(h.model->Step(0, *inputs[0], h.out.get()), Status::kOk);
  EXPECT_EQ(counter.count(), 0u) << counter.bytes() << " bytes allocated on the step path";
  // The engine does not use Eigen (its products are sharp/ops/gemm.h), so Eigen's
  // internal malloc cannot be reached from Step either.
}

TEST(EngineMemoryTest, StateHoldsTheCompactedScene) {
  const WeightBlob* blob = BiasedBlob();
  REQUIRE_BLOB(blob);
  Harness<SmallCfg> h;
  auto trace = std::make_unique<StepTrace<SmallCfg>>();
  ASSERT_STATUS(h.model->Init(*blob), Status::kOk);
  MakeScene(8, 10, 12, 36, h.in.get());
  h.in->agent_ids[1] = (int64_t{1} << 40) + 1;  // not representable in float32
  ASSERT_STATUS(h.model->Step(0, *h.in, h.out.get(), trace.get()), Status::kOk);
  const StreamState<SmallCfg>& st = *h.model->stream_state(0);
  EXPECT_TRUE(st.has_previous);
  EXPECT_FALSE(trace->has_previous);
  int valid_agents = 0, valid_lanes = 0;
  for (int r = 0; r < h.in->num_agents; ++r) valid_agents += h.in->x_key_valid_mask[r];
  for (int r = 0; r < h.in->num_lanes; ++r) valid_lanes += h.in->lane_key_valid_mask[r];
  ASSERT_EQ(st.num_agents, valid_agents);
  ASSERT_EQ(st.num_tokens, valid_agents + valid_lanes);
  EXPECT_EQ(st.ids[1], static_cast<float>((int64_t{1} << 40) + 1));  // int64 -> float32 as torch
  EXPECT_EQ(st.origin[0], h.in->origin[0]);
  EXPECT_EQ(st.theta, h.in->theta);
  EXPECT_EQ(st.timestamp, h.in->timestamp);
  for (int j = 0; j < st.num_tokens; ++j) {
    const int src = st.source_index[j];
    ASSERT_TRUE(trace->token_valid[src]);
    EXPECT_EQ(st.IsAgent(j), src < h.in->num_agents);
    EXPECT_EQ(0, std::memcmp(st.x_encoder[j], trace->scene_encoded[src], sizeof(float) * SmallCfg::kEmbedDim));
  }
  for (int src = 0; src < h.in->num_agents + h.in->num_lanes; ++src) {
    if (trace->token_valid[src]) continue;
    for (int c = 0; c < SmallCfg::kEmbedDim; ++c) ASSERT_EQ(trace->scene_encoded[src][c], 0.0f);
  }
  EXPECT_EQ(0, std::memcmp(st.x_mode, trace->modes_relayed, sizeof st.x_mode));
  EXPECT_EQ(0, std::memcmp(trace->decoder_modes, trace->modes_relayed, sizeof st.x_mode));  // no relay at a first step
  // glo_y_hat = y_hat @ R^-1: rotating it back by R gives y_hat.
  float s, c;
  ops::SinCosF(h.in->theta, &s, &c);
  for (int k = 0; k < SmallCfg::kNumModes; ++k) {
    for (int t = 0; t < SmallCfg::kFutureSteps; ++t) {
      const float gx = st.glo_y_hat[k][t][0], gy = st.glo_y_hat[k][t][1];
      EXPECT_NEAR(gx * c + gy * s, h.out->y_hat[k][t][0], 1e-4f * (1 + std::fabs(h.out->y_hat[k][t][0])));
      EXPECT_NEAR(-gx * s + gy * c, h.out->y_hat[k][t][1], 1e-4f * (1 + std::fabs(h.out->y_hat[k][t][1])));
    }
  }
  // Probabilities are the softmax of the logits.
  float sum = 0.0f;
  for (int k = 0; k < SmallCfg::kNumModes; ++k) sum += h.out->probability[k];
  EXPECT_NEAR(sum, 1.0f, 1e-6f);
  EXPECT_EQ(h.out->num_others, h.in->num_agents - 1);
}

TEST(EngineMemoryTest, TraceDoesNotChangeResults) {
  const WeightBlob* blob = UnbiasedBlob();
  REQUIRE_BLOB(blob);
  Harness<SmallUnbiasedCfg> a, b;
  auto trace = std::make_unique<StepTrace<SmallUnbiasedCfg>>();
  ASSERT_STATUS(a.model->Init(*blob), Status::kOk);
  ASSERT_STATUS(b.model->Init(*blob), Status::kOk);
  for (int step = 10; step <= 40; step += 10) {
    MakeScene(9, step, 15, 47, a.in.get());
    ASSERT_STATUS(a.model->Step(0, *a.in, a.out.get(), trace.get()), Status::kOk);
    ASSERT_STATUS(b.model->Step(0, *a.in, b.out.get()), Status::kOk);
    EXPECT_TRUE(SameBytes(*a.out, *b.out)) << step;
    EXPECT_EQ(trace->has_previous, step > 10);
  }
  EXPECT_TRUE(SameBytes(*a.model->stream_state(0), *b.model->stream_state(0)));
  // With a previous step the target-centric sets exist; token 0 is in every set.
  for (int k = 0; k < SmallUnbiasedCfg::kNumModes; ++k) {
    ASSERT_GE(trace->target_count[k], 1);
    EXPECT_EQ(trace->target_members[k][0], 0);
  }
}

// Padding rows are not on the compact token axis: whatever they hold, and
// wherever they sit, the results are bit-identical.
TEST(EngineMemoryTest, PaddingRowsDoNotMatter) {
  const WeightBlob* blob = BiasedBlob();
  REQUIRE_BLOB(blob);
  Harness<SmallCfg> plain, padded;
  ASSERT_STATUS(plain.model->Init(*blob), Status::kOk);
  ASSERT_STATUS(padded.model->Init(*blob), Status::kOk);
  auto in = std::make_unique<ModelInput<SmallCfg>>();
  for (int step = 10; step <= 30; step += 10) {
    MakeScene(10, step, 9, 30, plain.in.get());
    ASSERT_STATUS(plain.model->Step(0, *plain.in, plain.out.get()), Status::kOk);
    // Same scene with a garbage padding row after agent 3 and after lane 10.
    const ModelInput<SmallCfg>& p = *plain.in;
    ModelInput<SmallCfg>& q = *in;
    std::memset(static_cast<void*>(&q), 0, sizeof q);
    q.num_agents = p.num_agents + 1;
    q.num_lanes = p.num_lanes + 1;
    auto copy_agent = [&](int from, int to) {
      std::memcpy(q.x_positions_diff[to], p.x_positions_diff[from], sizeof q.x_positions_diff[to]);
      std::memcpy(q.x_velocity_diff[to], p.x_velocity_diff[from], sizeof q.x_velocity_diff[to]);
      std::memcpy(q.x_valid_mask[to], p.x_valid_mask[from], sizeof q.x_valid_mask[to]);
      std::memcpy(q.x_centers[to], p.x_centers[from], sizeof q.x_centers[to]);
      std::memcpy(q.x_angles[to], p.x_angles[from], sizeof q.x_angles[to]);
      q.x_key_valid_mask[to] = p.x_key_valid_mask[from];
      q.x_type[to] = p.x_type[from];
      q.agent_ids[to] = p.agent_ids[from];
    };
    auto copy_lane = [&](int from, int to) {
      std::memcpy(q.lane_positions[to], p.lane_positions[from], sizeof q.lane_positions[to]);
      std::memcpy(q.lane_valid_mask[to], p.lane_valid_mask[from], sizeof q.lane_valid_mask[to]);
      std::memcpy(q.lane_centers[to], p.lane_centers[from], sizeof q.lane_centers[to]);
      q.lane_angles[to] = p.lane_angles[from];
      q.lane_key_valid_mask[to] = p.lane_key_valid_mask[from];
      q.lane_ids[to] = p.lane_ids[from];
    };
    for (int r = 0; r < p.num_agents; ++r) copy_agent(r, r < 4 ? r : r + 1);
    for (int r = 0; r < p.num_lanes; ++r) copy_lane(r, r < 11 ? r : r + 1);
    q.x_centers[4][0] = 1e4f;  // garbage in the padding rows (valid steps, odd type, same id as the focal)
    q.x_valid_mask[4][9] = true;
    q.x_type[4] = 99;
    q.agent_ids[4] = p.agent_ids[0];
    q.lane_positions[11][3][1] = -7e3f;
    q.lane_valid_mask[11][0] = true;
    q.lane_ids[11] = p.lane_ids[0];
    q.origin[0] = p.origin[0];
    q.origin[1] = p.origin[1];
    q.theta = p.theta;
    q.timestamp = p.timestamp;
    ASSERT_STATUS(padded.model->Step(0, q, padded.out.get()), Status::kOk);
    EXPECT_EQ(0, std::memcmp(plain.out->y_hat, padded.out->y_hat, sizeof plain.out->y_hat)) << step;
    EXPECT_EQ(0, std::memcmp(plain.out->pi, padded.out->pi, sizeof plain.out->pi)) << step;
    for (int r = 1; r < p.num_agents; ++r) {
      const int rq = r < 4 ? r : r + 1;
      EXPECT_EQ(0, std::memcmp(plain.out->y_hat_others[r - 1], padded.out->y_hat_others[rq - 1],
                               sizeof plain.out->y_hat_others[0]))
          << step << " agent " << r;
    }
    for (int c = 0; c < SmallCfg::kFutureSteps; ++c) EXPECT_EQ(padded.out->y_hat_others[3][c][0], 0.0f);
    const auto& sa = *plain.model->stream_state(0);
    const auto& sb = *padded.model->stream_state(0);
    ASSERT_EQ(sa.num_tokens, sb.num_tokens);
    EXPECT_EQ(0, std::memcmp(sa.x_encoder, sb.x_encoder, sizeof sa.x_encoder));
    EXPECT_EQ(0, std::memcmp(sa.ids, sb.ids, sizeof sa.ids));
  }
}

}  // namespace
}  // namespace sharp
