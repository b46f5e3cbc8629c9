// MultiAgentModel (sharp/model/multi_agent_model.h): variant checks at Init,
// validation without side effects, the row/consistency/memory contract,
// determinism (1 vs 2 workers, golden bits), zero heap after Init. Parity
// with the PyTorch reference is tests/python/test_ma_engine_parity.py; here
// the engine is checked against its own contract on the random MA test
// checkpoint ($SHARP_TESTDATA/rt_ma_seed4.bin) and the SA one (rt_seed1.bin).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sharp/blob/blob_loader.h"
#include "sharp/engine_config.h"
#include "sharp/model/frame_geometry.h"
#include "sharp/model/multi_agent_model.h"
#include "sharp/model/sharp_model.h"
#include "sharp/ops/float_math.h"
#include "sharp/ops/gemm.h"
#include "sharp/parallel.h"
#include "sharp_platform/file.h"
#include "sharp_platform/worker_pool.h"
#include "support/alloc_counter.h"
#include "support/fixture_blobs.h"

namespace sharp {
namespace {

using SmallCfg = Av2MaEngineConfig<16, 48, 4, true, 6>;  // 4 rows, 6 streams
using FullCfg = Av2MaDefault;
using Runner = TaskRunnerFor<platform::WorkerPool>;

#define EXPECT_STATUS(expr, want) EXPECT_STREQ(StatusName(expr), StatusName(want))
#define ASSERT_STATUS(expr, want) ASSERT_STREQ(StatusName(expr), StatusName(want))

// ---------------------------------------------------------------- blobs
// rt_ma_seed4.bin (random MA checkpoint, seed 4, biased), or null.
const WeightBlob* MaBlob() {
  static platform::AlignedFile file;
  static WeightBlob blob;
  static bool tried = false, ok = false;
  if (!tried) {
    tried = true;
    const char* dir = std::getenv("SHARP_TESTDATA");
    if (dir != nullptr) {
      const std::string path = std::string(dir) + "/rt_ma_seed4.bin";
      ok = platform::ReadFileAligned(path.c_str(), &file) &&
           LoadWeightBlob(file.data(), file.size(), kAv2MaModelConfig, &blob) == Status::kOk;
    }
  }
  return ok ? &blob : nullptr;
}

#define REQUIRE_MA_BLOB(ptr) \
  if ((ptr) == nullptr) GTEST_SKIP() << "SHARP_TESTDATA/rt_ma_seed4.bin not available (make_test_blobs fixture)"

uint64_t Fnv1a(const void* data, size_t n, uint64_t h = 1469598103934665603ull) {
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

template <class T>
bool SameBytes(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

// ---------------------------------------------------------------- scenes
// One row's input in its own frame: the row agent (id 100 + row) at the
// origin, a pool of neighbours that come and go, lanes with padding rows.
// `standing` makes the row agent's history (and usually its prediction) tiny.
template <class Cfg>
void MakeRow(uint32_t seed, int step, int row, int agents, int lanes, bool standing, ModelInput<Cfg>* in) {
  constexpr int T = Cfg::kHistorySteps, P = Cfg::kLanePoints;
  std::memset(static_cast<void*>(in), 0, sizeof(*in));
  // Raw mt19937 draws (fixed by the standard) and our own sin/cos: same inputs everywhere.
  std::mt19937 rng(seed * 1000003u + static_cast<uint32_t>(step) * 7919u + static_cast<uint32_t>(row));
  auto u = [&rng]() { return static_cast<float>(rng() >> 8) * (2.0f / 16777216.0f) - 1.0f; };
  in->num_agents = agents;
  in->num_lanes = lanes;
  for (int r = 0; r < agents - (agents > 2 ? 1 : 0); ++r) {  // last row padding
    const bool focal = r == 0;
    if (!focal && (r * 5 + step) % 7 == 0) continue;  // absent at this step
    in->x_key_valid_mask[r] = true;
    const int first = focal ? 0 : (r + step) % 4;
    const float speed = focal && standing ? 0.01f : 1.2f;
    for (int t = 0; t < T; ++t) {
      const bool valid = t >= first;
      in->x_valid_mask[r][t] = valid;
      const bool both = valid && t > 0 && in->x_valid_mask[r][t - 1];
      in->x_positions_diff[r][t][0] = both ? speed + 0.3f * speed * u() : 0.0f;
      in->x_positions_diff[r][t][1] = both ? 0.2f * speed * u() : 0.0f;
      in->x_velocity_diff[r][t] = both ? 0.3f * speed * u() : 0.0f;
      in->x_angles[r][t] = valid ? 3.0f * u() : 0.0f;
    }
    in->x_centers[r][0] = focal ? 0.0f : 40.0f * u();
    in->x_centers[r][1] = focal ? 0.0f : 40.0f * u();
    if (focal) in->x_angles[r][T - 1] = 0.0f;
    in->x_type[r] = static_cast<int32_t>((r + row) % Cfg::kActorTypes);
    in->agent_ids[r] = focal ? 100 + row : 1000 + r * 13;
  }
  for (int l = 0; l < lanes; ++l) {
    if (l == lanes - 1 && lanes > 2) {
      in->lane_ids[l] = 0.2345f;  // collate padding value
      continue;
    }
    in->lane_key_valid_mask[l] = true;
    const float cx = 60.0f * u(), cy = 60.0f * u(), a = 3.1f * u();
    float sa, ca;
    ops::SinCosF(a, &sa, &ca);
    for (int p = 0; p < P; ++p) {
      in->lane_valid_mask[l][p] = true;
      in->lane_positions[l][p][0] = cx + (p - 9.5f) * 1.5f * ca;
      in->lane_positions[l][p][1] = cy + (p - 9.5f) * 1.5f * sa;
    }
    in->lane_centers[l][0] = cx;
    in->lane_centers[l][1] = cy;
    in->lane_angles[l] = a;
    in->lane_ids[l] = 0.37f * static_cast<float>(l + 10 * row) + 0.5f;
  }
  in->origin[0] = 3000.0f + 5.0f * static_cast<float>(step) + 17.0f * static_cast<float>(row);
  in->origin[1] = -800.0f + 1.0f * static_cast<float>(step) - 9.0f * static_cast<float>(row);
  in->theta = std::fmod(2.9f + 0.17f * static_cast<float>(step) + 1.3f * static_cast<float>(row), 6.2831853f) -
              3.1415927f;
  in->timestamp = static_cast<float>(step) * 0.1f;
}

// A scene of `rows` rows at `step` (rows share the timestamp).
template <class Cfg>
struct Scene {
  std::vector<std::unique_ptr<ModelInput<Cfg>>> inputs;
  std::vector<const ModelInput<Cfg>*> ptrs;
  void Make(uint32_t seed, int step, int rows, int agents, int lanes, int standing_row = -1) {
    inputs.clear();
    ptrs.clear();
    for (int r = 0; r < rows; ++r) {
      inputs.push_back(std::make_unique<ModelInput<Cfg>>());
      MakeRow(seed, step, r, agents - (r % 3), lanes - 2 * (r % 2), r == standing_row, inputs.back().get());
      ptrs.push_back(inputs.back().get());
    }
  }
};

template <class Cfg>
struct Harness {
  std::unique_ptr<MultiAgentModel<Cfg>> model = std::make_unique<MultiAgentModel<Cfg>>();
  std::unique_ptr<MultiAgentOutput<Cfg>> out = std::make_unique<MultiAgentOutput<Cfg>>();
  std::unique_ptr<ConsistencyTrace<Cfg>> trace = std::make_unique<ConsistencyTrace<Cfg>>();
};

// ---------------------------------------------------------------- variants
TEST(MultiAgentInitTest, RefusesASingleAgentBlob) {
  const WeightBlob* sa = testing::BiasedFixtureBlob();
  SHARP_REQUIRE_FIXTURE_BLOB(sa);
  Harness<SmallCfg> h;
  EXPECT_STATUS(h.model->Init(*sa), Status::kBlobVariantMismatch);
  EXPECT_FALSE(h.model->initialized());
  Scene<SmallCfg> s;
  s.Make(1, 10, 2, 12, 20);
  const int streams[] = {0, 1};
  EXPECT_STATUS(h.model->Step(streams, s.ptrs.data(), 2, h.out.get()), Status::kStepNotInitialized);
}

TEST(MultiAgentInitTest, SingleAgentModelRefusesAMultiAgentBlob) {
  const WeightBlob* ma = MaBlob();
  REQUIRE_MA_BLOB(ma);
  auto sa = std::make_unique<SharpModel<Av2EngineConfig<16, 48>>>();
  EXPECT_STATUS(sa->Init(*ma), Status::kBlobVariantMismatch);
  EXPECT_FALSE(sa->initialized());
  Harness<SmallCfg> h;
  EXPECT_STATUS(h.model->Init(*ma), Status::kOk);
  EXPECT_TRUE(h.model->initialized());
  EXPECT_EQ(h.model->packed_weight_floats(), 0u);  // no panels: nothing packed
  auto buffer = std::make_unique<model::PanelBuffer<MultiAgentModel<SmallCfg>>>();
  model::WeightPanels small = buffer->panels();
  small.buffer_floats -= 1;
  EXPECT_STATUS(h.model->Init(*ma, small), Status::kPackBufferTooSmall);
  EXPECT_FALSE(h.model->initialized());
  EXPECT_STATUS(h.model->Init(*ma, buffer->panels()), Status::kOk);
  EXPECT_EQ(h.model->packed_weight_floats(),
            SharpModel<SmallCfg>::kPackedWeightFloats + MultiAgentModel<SmallCfg>::kPackedConsistencyFloats);
}

TEST(MultiAgentInitTest, UnbiasedMaConfigRefusesTheBiasedBlob) {
  const WeightBlob* ma = MaBlob();
  REQUIRE_MA_BLOB(ma);
  auto m = std::make_unique<MultiAgentModel<Av2MaEngineConfig<16, 48, 4, false>>>();
  EXPECT_STATUS(m->Init(*ma), Status::kBlobConfigMismatch);
}

// ---------------------------------------------------------------- the step's contract
// Row 0 of a first step is exactly the single-agent model (it starts from
// mode_embed and nothing has overwritten its memory yet); the other rows start
// from new_mode_embed, so they differ from the single-agent model on the same input.
TEST(MultiAgentStepTest, ReferenceRowIsTheSingleAgentForwardOthersUseNewModeEmbed) {
  const WeightBlob* ma = MaBlob();
  REQUIRE_MA_BLOB(ma);
  Harness<SmallCfg> h;
  ASSERT_STATUS(h.model->Init(*ma), Status::kOk);
  auto sa = std::make_unique<SharpModel<SmallCfg>>();
  ASSERT_STATUS(sa->Init(*ma), Status::kOk);
  auto so = std::make_unique<ModelOutput<SmallCfg>>();
  Scene<SmallCfg> s;
  s.Make(2, 10, 3, 14, 30);
  const int streams[] = {4, 1, 2};
  ASSERT_STATUS(h.model->Step(streams, s.ptrs.data(), 3, h.out.get()), Status::kOk);
  for (int r = 0; r < 3; ++r) {
    ASSERT_STATUS(sa->Step(r, *s.ptrs[r], so.get()), Status::kOk);
    const bool same = std::memcmp(so->y_hat, h.out->y_hat[r], sizeof so->y_hat) == 0 &&
                      std::memcmp(so->pi, h.out->pi[r], sizeof so->pi) == 0;
    EXPECT_EQ(same, r == 0) << "row " << r;
    if (r == 0) EXPECT_EQ(std::memcmp(so->probability, h.out->probability[0], sizeof so->probability), 0);
  }
  EXPECT_EQ(h.out->num_rows, 3);
}

// The memory of every row holds the world-level results; the output and the trace agree.
TEST(MultiAgentStepTest, MemoryHoldsTheConsistencyResults) {
  const WeightBlob* ma = MaBlob();
  REQUIRE_MA_BLOB(ma);
  Harness<SmallCfg> h;
  ASSERT_STATUS(h.model->Init(*ma), Status::kOk);
  Scene<SmallCfg> s;
  const int streams[] = {3, 0, 5, 1};
  for (int step : {10, 20}) {
    s.Make(3, step, 4, 16, 48, /*standing_row=*/2);
    ASSERT_STATUS(h.model->Step(streams, s.ptrs.data(), 4, h.out.get(), h.trace.get()), Status::kOk);
    const auto& o = *h.out;
    const auto& t = *h.trace;
    EXPECT_EQ(t.num_rows, 4);
    EXPECT_EQ(std::memcmp(t.pi, o.world_pi, sizeof o.world_pi), 0);
    EXPECT_EQ(std::memcmp(t.y_hat, o.world_y_hat, sizeof o.world_y_hat), 0);
    EXPECT_EQ(t.type_index[0], 0);
    EXPECT_FALSE(t.standing[0]);
    float sum = 0.0f;
    for (int k = 0; k < SmallCfg::kNumModes; ++k) sum += o.world_probability[k];
    EXPECT_NEAR(sum, 1.0f, 1e-6f);
    int pooled = 0;
    for (int r = 0; r < 4; ++r) pooled += t.standing[r] ? 0 : 1;
    EXPECT_EQ(t.pooled_count, pooled);
    for (int r = 0; r < 4; ++r) {
      const StreamState<SmallCfg>& st = *h.model->stream_state(streams[r]);
      EXPECT_TRUE(st.has_previous);
      for (int k = 0; k < SmallCfg::kNumModes; ++k) {
        EXPECT_EQ(std::memcmp(st.x_mode[k], t.x_mode[k][r], sizeof st.x_mode[k]), 0) << r << " " << k;
        float glo[SmallCfg::kFutureSteps][2];
        model::WorldOriented(&o.world_y_hat[k][r][0][0], SmallCfg::kFutureSteps, s.ptrs[r]->theta, &glo[0][0]);
        EXPECT_EQ(std::memcmp(st.glo_y_hat[k], glo, sizeof glo), 0) << r << " " << k;
      }
    }
  }
  // Trace rows beyond num_rows are zero: a 2-row step on the same model.
  s.Make(3, 30, 2, 16, 48);
  ASSERT_STATUS(h.model->Step(streams, s.ptrs.data(), 2, h.out.get(), h.trace.get()), Status::kOk);
  for (int k = 0; k < SmallCfg::kNumModes; ++k) {
    for (int r = 2; r < SmallCfg::kMaxRows; ++r) {
      for (int j = 0; j < SmallCfg::kEmbedDim; ++j) ASSERT_EQ(h.trace->x_mode[k][r][j], 0.0f);
      ASSERT_EQ(h.out->world_y_hat[k][r][SmallCfg::kFutureSteps - 1][0], 0.0f);
    }
  }
}

// The consistency module changes the trajectories (it replaces, not adds to, the SA ones),
// and a row's memory depends on the other rows (through the consistency module).
TEST(MultiAgentStepTest, RowsInteractThroughTheConsistencyModule) {
  const WeightBlob* ma = MaBlob();
  REQUIRE_MA_BLOB(ma);
  Harness<SmallCfg> a, b;
  ASSERT_STATUS(a.model->Init(*ma), Status::kOk);
  ASSERT_STATUS(b.model->Init(*ma), Status::kOk);
  Scene<SmallCfg> s3, s2;
  s3.Make(4, 10, 3, 14, 30);
  s2.Make(4, 10, 2, 14, 30);  // the same first two rows
  ASSERT_EQ(std::memcmp(s3.ptrs[1], s2.ptrs[1], sizeof(ModelInput<SmallCfg>)), 0);
  const int streams[] = {0, 1, 2};
  ASSERT_STATUS(a.model->Step(streams, s3.ptrs.data(), 3, a.out.get()), Status::kOk);
  ASSERT_STATUS(b.model->Step(streams, s2.ptrs.data(), 2, b.out.get()), Status::kOk);
  // Same SA row outputs, different worlds.
  EXPECT_EQ(std::memcmp(a.out->y_hat[1], b.out->y_hat[1], sizeof a.out->y_hat[1]), 0);
  EXPECT_NE(std::memcmp(a.out->world_y_hat[0][1], b.out->world_y_hat[0][1], sizeof a.out->world_y_hat[0][1]), 0);
  EXPECT_NE(std::memcmp(a.out->world_y_hat[0][0], a.out->y_hat[0], sizeof a.out->y_hat[0]), 0);
  EXPECT_NE(std::memcmp(a.model->stream_state(1)->x_mode, b.model->stream_state(1)->x_mode,
                        sizeof a.model->stream_state(1)->x_mode),
            0);
}

// A row whose stream has no memory runs as a first step while the others stream:
// its row output equals that of a model on which every row is new.
TEST(MultiAgentStepTest, LateRowRunsAsAFirstStep) {
  const WeightBlob* ma = MaBlob();
  REQUIRE_MA_BLOB(ma);
  Harness<SmallCfg> h, fresh;
  ASSERT_STATUS(h.model->Init(*ma), Status::kOk);
  ASSERT_STATUS(fresh.model->Init(*ma), Status::kOk);
  Scene<SmallCfg> s;
  const int two[] = {0, 1};
  s.Make(5, 10, 2, 14, 30);
  ASSERT_STATUS(h.model->Step(two, s.ptrs.data(), 2, h.out.get()), Status::kOk);
  const int three[] = {0, 1, 2};
  s.Make(5, 20, 3, 14, 30);
  ASSERT_STATUS(h.model->Step(three, s.ptrs.data(), 3, h.out.get()), Status::kOk);
  ASSERT_STATUS(fresh.model->Step(three, s.ptrs.data(), 3, fresh.out.get()), Status::kOk);
  EXPECT_EQ(std::memcmp(h.out->y_hat[2], fresh.out->y_hat[2], sizeof h.out->y_hat[2]), 0);
  EXPECT_NE(std::memcmp(h.out->y_hat[1], fresh.out->y_hat[1], sizeof h.out->y_hat[1]), 0);
  EXPECT_TRUE(h.model->stream_state(2)->has_previous);
  EXPECT_FLOAT_EQ(h.model->stream_state(2)->timestamp, 2.0f);
  h.model->ResetStream(1);
  EXPECT_FALSE(h.model->stream_state(1)->has_previous);
}

// Every refused step leaves the output and every stream state byte-identical.
TEST(MultiAgentStepTest, RefusedStepsChangeNothing) {
  const WeightBlob* ma = MaBlob();
  REQUIRE_MA_BLOB(ma);
  Harness<SmallCfg> h;
  ASSERT_STATUS(h.model->Init(*ma), Status::kOk);
  Scene<SmallCfg> s;
  const int streams[] = {0, 1, 2, 3};
  s.Make(6, 10, 3, 14, 30);
  ASSERT_STATUS(h.model->Step(streams, s.ptrs.data(), 3, h.out.get()), Status::kOk);
  auto out_before = std::make_unique<MultiAgentOutput<SmallCfg>>(*h.out);
  std::vector<StreamState<SmallCfg>> before;
  for (int i = 0; i < SmallCfg::kMaxStreams; ++i) before.push_back(*h.model->stream_state(i));
  auto unchanged = [&]() {
    bool same = SameBytes(*out_before, *h.out);
    for (int i = 0; i < SmallCfg::kMaxStreams; ++i) same = same && SameBytes(before[i], *h.model->stream_state(i));
    return same;
  };
  s.Make(6, 20, 4, 14, 30);
  const ModelInput<SmallCfg>* const* rows = s.ptrs.data();
  // Null arguments and row counts.
  EXPECT_STATUS(h.model->Step(nullptr, rows, 3, h.out.get()), Status::kInvalidArgument);
  EXPECT_STATUS(h.model->Step(streams, nullptr, 3, h.out.get()), Status::kInvalidArgument);
  EXPECT_STATUS(h.model->Step(streams, rows, 3, nullptr), Status::kInvalidArgument);
  EXPECT_STATUS(h.model->Step(streams, rows, 0, h.out.get()), Status::kStepBadRowCount);
  EXPECT_STATUS(h.model->Step(streams, rows, SmallCfg::kMaxRows + 1, h.out.get()), Status::kStepBadRowCount);
  EXPECT_EQ(h.model->bad_row(), -1);
  EXPECT_TRUE(unchanged());
  // Stream indices.
  const int dup[] = {0, 1, 0};
  EXPECT_STATUS(h.model->Step(dup, rows, 3, h.out.get()), Status::kInvalidArgument);
  EXPECT_EQ(h.model->bad_row(), 2);
  const int out_of_range[] = {0, SmallCfg::kMaxStreams, 1};
  EXPECT_STATUS(h.model->Step(out_of_range, rows, 3, h.out.get()), Status::kStepBadStream);
  EXPECT_EQ(h.model->bad_row(), 1);
  const int negative[] = {-1, 1};
  EXPECT_STATUS(h.model->Step(negative, rows, 2, h.out.get()), Status::kStepBadStream);
  EXPECT_EQ(h.model->bad_row(), 0);
  const ModelInput<SmallCfg>* with_null[] = {rows[0], nullptr};
  EXPECT_STATUS(h.model->Step(streams, with_null, 2, h.out.get()), Status::kInvalidArgument);
  EXPECT_EQ(h.model->bad_row(), 1);
  EXPECT_TRUE(unchanged());
  // A bad last row: every earlier row is valid, nothing may have run.
  s.inputs[3]->num_lanes = 0;
  EXPECT_STATUS(h.model->Step(streams, rows, 4, h.out.get()), Status::kStepBadLaneCount);
  EXPECT_EQ(h.model->bad_row(), 3);
  s.inputs[3]->num_lanes = 30;
  s.inputs[2]->x_centers[0][0] = NAN;
  EXPECT_STATUS(h.model->Step(streams, rows, 4, h.out.get()), Status::kStepNonFiniteInput);
  EXPECT_EQ(h.model->bad_row(), 2);
  s.inputs[2]->x_centers[0][0] = 0.0f;
  s.inputs[1]->timestamp = 1.0f;  // == the stream's previous step
  EXPECT_STATUS(h.model->Step(streams, rows, 4, h.out.get()), Status::kStepTimestampNotIncreasing);
  EXPECT_EQ(h.model->bad_row(), 1);
  s.inputs[1]->timestamp = 2.0f;
  s.inputs[0]->x_key_valid_mask[0] = false;
  EXPECT_STATUS(h.model->Step(streams, rows, 4, h.out.get()), Status::kStepFocalAgentInvalid);
  EXPECT_EQ(h.model->bad_row(), 0);
  EXPECT_TRUE(unchanged());
  // Repaired, the same step runs.
  s.inputs[0]->x_key_valid_mask[0] = true;
  EXPECT_STATUS(h.model->Step(streams, rows, 4, h.out.get()), Status::kOk);
  EXPECT_EQ(h.model->bad_row(), -1);
  EXPECT_FALSE(unchanged());
}

// ---------------------------------------------------------------- determinism
// A fixed stream: 3 rows, then a 4th row joins (late), a standing row, a 2 s gap.
template <class Cfg>
uint64_t RunFixedStream(MultiAgentModel<Cfg>* m, MultiAgentOutput<Cfg>* out, ConsistencyTrace<Cfg>* trace,
                        std::vector<uint64_t>* per_step = nullptr) {
  Scene<Cfg> s;
  const int streams[] = {2, 0, 3, 1};
  uint64_t hash = Fnv1a(nullptr, 0);
  const int steps[][2] = {{10, 3}, {20, 3}, {30, 4}, {50, 4}, {60, 4}};
  for (const auto& st : steps) {
    s.Make(7, st[0], st[1], Cfg::kMaxAgents, Cfg::kMaxLanes, /*standing_row=*/1);
    if (m->Step(streams, s.ptrs.data(), st[1], out, trace) != Status::kOk) return 0;
    hash = Fnv1a(out, sizeof(*out), hash);
    if (per_step != nullptr) per_step->push_back(Fnv1a(out, sizeof(*out)));
  }
  for (int i = 0; i < Cfg::kMaxStreams; ++i) hash = Fnv1a(m->stream_state(i), sizeof(StreamState<Cfg>), hash);
  return hash;
}

TEST(MultiAgentDeterminismTest, OneAndTwoWorkersGiveTheSameBits) {
  const WeightBlob* ma = MaBlob();
  REQUIRE_MA_BLOB(ma);
  using Cfg = Av2MaEngineConfig<64, 256, 4>;
  Harness<Cfg> a, b;
  ASSERT_STATUS(a.model->Init(*ma), Status::kOk);
  ASSERT_STATUS(b.model->Init(*ma), Status::kOk);
  platform::WorkerPool pool;
  ASSERT_TRUE(pool.Init(2));
  Runner runner(&pool);
  ASSERT_STATUS(b.model->SetTaskRunner(&runner), Status::kOk);
  std::vector<uint64_t> sa, sb;
  const uint64_t ha = RunFixedStream(a.model.get(), a.out.get(), a.trace.get(), &sa);
  const uint64_t hb = RunFixedStream(b.model.get(), b.out.get(), b.trace.get(), &sb);
  ASSERT_NE(ha, 0u);
  EXPECT_EQ(sa, sb);
  EXPECT_EQ(ha, hb);
  EXPECT_TRUE(SameBytes(*a.trace, *b.trace));
  // One row on two workers (the row's blocks split instead of the rows).
  Scene<Cfg> s;
  s.Make(8, 10, 1, 64, 256);
  const int one[] = {3};
  a.model->ResetStream(3);
  b.model->ResetStream(3);
  ASSERT_STATUS(a.model->Step(one, s.ptrs.data(), 1, a.out.get()), Status::kOk);
  ASSERT_STATUS(b.model->Step(one, s.ptrs.data(), 1, b.out.get()), Status::kOk);
  EXPECT_TRUE(SameBytes(*a.out, *b.out));
  EXPECT_TRUE(SameBytes(*a.model->stream_state(3), *b.model->stream_state(3)));
}

TEST(MultiAgentDeterminismTest, GoldenBits) {
  const WeightBlob* ma = MaBlob();
  REQUIRE_MA_BLOB(ma);
  constexpr uint32_t kBlobCrc = 0x811ae766u;  // rt_ma_seed4.bin the hashes were recorded with
  constexpr uint64_t kGoldenPortable = 0x86a051e6b6578bdfull;  // multiply then add (SSE2 set)
  constexpr uint64_t kGoldenFma = 0x9a8da348d04ccf0dull;       // fused multiply-add (AVX2+FMA, AVX-512, NEON+FMA)
  // Per kernel set (sharp/ops/kernel_set.h order), each set this CPU runs
  // (x86-64 and, under qemu in .ci/cross.sh, AArch64 and armhf).
  constexpr uint64_t kGolden[ops::kKernelSetCount] = {kGoldenPortable, kGoldenFma, kGoldenFma, kGoldenFma};
  // The same bits with no panels, with the companion file and from the
  // single-file panel form (sharp-pack --single-file).
  const PackedWeights* pack = testing::FixturePack("rt_ma_seed4.pack", ma);
  ASSERT_NE(pack, nullptr) << "rt_ma_seed4.pack (make_test_blobs) missing or refused";
  const WeightBlob* single = testing::FixtureSingleFile("rt_ma_seed4.single.bin", kAv2MaModelConfig);
  ASSERT_NE(single, nullptr) << "rt_ma_seed4.single.bin (make_test_blobs) missing or refused";
  const WeightBlob* blobs[3] = {ma, ma, single};
  const model::WeightPanels panels[3] = {model::WeightPanels(), model::WeightPanels{pack, nullptr, 0},
                                         model::WeightPanels()};
  const char* names[3] = {"no panels", "companion", "single file"};
  const ops::KernelSet active = ops::ActiveKernelSet();
  for (int set = 0; set < ops::kKernelSetCount; ++set) {
    for (int source = 0; source < 3; ++source) {
      if (!ops::UseKernelSet(static_cast<ops::KernelSet>(set))) continue;
      SCOPED_TRACE(ops::GemmIsaName());
      SCOPED_TRACE(names[source]);
      Harness<SmallCfg> h;
      ASSERT_STATUS(h.model->Init(*blobs[source], panels[source]), Status::kOk);
      const uint64_t hash = RunFixedStream<SmallCfg>(h.model.get(), h.out.get(), nullptr);
      ASSERT_NE(hash, 0u);
      if (ma->header().crc32 != kBlobCrc) {
        ASSERT_TRUE(ops::UseKernelSet(active));
        GTEST_SKIP() << "fixture blob changed (crc 0x" << std::hex << ma->header().crc32 << "); hash 0x" << hash;
      }
      EXPECT_EQ(hash, kGolden[set]) << std::hex << "0x" << hash;
    }
  }
  ASSERT_TRUE(ops::UseKernelSet(active));
}

// ---------------------------------------------------------------- memory and heap
TEST(MultiAgentHeapTest, NoAllocationAfterInitSerialAndThreaded) {
  const WeightBlob* ma = MaBlob();
  REQUIRE_MA_BLOB(ma);
  Harness<FullCfg> h;
  ASSERT_STATUS(h.model->Init(*ma), Status::kOk);
  platform::WorkerPool pool;
  ASSERT_TRUE(pool.Init(2));
  Runner runner(&pool);
  std::vector<std::unique_ptr<Scene<FullCfg>>> scenes;
  const int plan[][2] = {{10, 8}, {20, 8}, {30, 3}, {40, 1}, {50, 8}};
  for (const auto& p : plan) {
    scenes.push_back(std::make_unique<Scene<FullCfg>>());
    scenes.back()->Make(9, p[0], p[1], 64, 256, 2);
  }
  const int streams[] = {0, 1, 2, 3, 4, 5, 6, 7};
  {
    testing::AllocationCounter probe;
    int* volatile p = new int(1);
    delete p;
    ASSERT_EQ(probe.count(), 1u);
  }
  testing::AllocationCounter counter;
  for (int pass = 0; pass < 2; ++pass) {
    ASSERT_STATUS(h.model->SetTaskRunner(pass == 0 ? nullptr : &runner), Status::kOk);
    for (int i = 0; i < SharpModel<FullCfg>::kStreams; ++i) h.model->ResetStream(i);
    for (size_t i = 0; i < scenes.size(); ++i) {
      const int n = static_cast<int>(scenes[i]->ptrs.size());
      ASSERT_STATUS(h.model->Step(streams, scenes[i]->ptrs.data(), n, h.out.get(), i == 2 ? h.trace.get() : nullptr),
                    Status::kOk);
    }
  }
  EXPECT_EQ(counter.count(), 0u) << counter.bytes() << " bytes allocated on the MA step path";
}

TEST(MultiAgentMemoryTest, SizeOfTheDefaultEngine) {
  // Fixed at compile time; the figure docs/ quote (MultiAgentModel<Av2MaDefault>).
  const size_t bytes = sizeof(MultiAgentModel<FullCfg>);
  RecordProperty("sizeof_multi_agent_model", std::to_string(bytes));
  std::printf("sizeof(MultiAgentModel<Av2MaDefault>) = %zu bytes (SharpModel part %zu)\n", bytes,
              sizeof(SharpModel<FullCfg>));
  // The MA part: under 1 MiB of row outputs and consistency buffers (the
  // packed weights live outside the model: model::WeightPanels).
  ASSERT_GT(bytes, sizeof(SharpModel<FullCfg>));
  EXPECT_LT(bytes - sizeof(SharpModel<FullCfg>), size_t{1} << 20);
}

}  // namespace
}  // namespace sharp
