// Containment of bad tracks, and the finite-output check.
//
//   * A bad non-target track (NaN/Inf, beyond float32 or beyond a plausibility
//     limit of scene_input.h, in a valid frame) is dropped from the step and
//     named in the result; the targets are predicted exactly (bit for bit) as
//     if the track were absent. A bad target gets kSceneBadTrack in its own
//     row; its stream is untouched; the other targets are predicted.
//   * The same in the multi-agent engine: a bad context track is dropped and
//     named, a bad row refuses the step (the MA engine's documented rule)
//     with kSceneBadTrack and bad_row, changing nothing.
//   * Values on the plausibility limits are accepted.
//   * The model's finite-output check (kStepNonFiniteOutput): an input that
//     passes the model's input checks but overflows the network returns the
//     status, writes neither the output nor the memory (SA: the stream goes on
//     from its last memory, bit-identical to a stream that never saw the bad
//     step); MA: every row's stream is reset.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/model/multi_agent_model.h"
#include "sharp/model/sharp_model.h"
#include "sharp/scene/preprocess.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "support/fixture_blobs.h"
#include "support/hardening_world.h"

namespace {

using sharp::Status;
using sharp::StatusName;
using sharp::scene::SceneInput;
using namespace sharp::testing::hardening;

using SaCfg = sharp::Av2EngineConfig<16, 32, true, 4>;
using SaEngine = sharp::engine::WorldEngine<SaCfg>;
using SaResult = sharp::engine::WorldStepResult<SaCfg, 4>;
using MaCfg = sharp::Av2MaEngineConfig<16, 32, 4, true, 5>;
using MaEngine = sharp::engine::MultiAgentWorldEngine<MaCfg>;
using MaResult = sharp::engine::MultiAgentStepResult<MaCfg>;

SaEngine g_sa, g_sa2;
MaEngine g_ma, g_ma2;
SceneInput g_scene, g_scene2;
SaResult g_r, g_r2;
MaResult g_mr, g_mr2;

constexpr int kNow = sharp::scene::kHistoryFrames - 1;
const double kNan = std::numeric_limits<double>::quiet_NaN();

#define REQUIRE_SA_BLOB()                                               \
  const sharp::WeightBlob* blob = sharp::testing::BiasedFixtureBlob(); \
  SHARP_REQUIRE_FIXTURE_BLOB(blob)
#define REQUIRE_MA_BLOB()                                          \
  const sharp::WeightBlob* blob = MaFixtureBlob(MaCfg::kModel); \
  if (blob == nullptr) GTEST_SKIP() << "SHARP_TESTDATA/rt_ma_seed4.bin not available"

bool SameRow(const SaEngine::TargetResult& a, const SaEngine::TargetResult& b) {
  return a.status == b.status && a.num_others == b.num_others &&
         std::memcmp(a.trajectories, b.trajectories, sizeof a.trajectories) == 0 &&
         std::memcmp(a.probabilities, b.probabilities, sizeof a.probabilities) == 0 &&
         std::memcmp(a.other_track_ids, b.other_track_ids, sizeof(int64_t) * a.num_others) == 0 &&
         std::memcmp(a.others, b.others, sizeof(double) * SaEngine::kTf * 2 * a.num_others) == 0;
}

// Two engines on the same stream: one sees the bad tracks (`spoil`), the other
// a scene without them. Their targets' results must be bit-identical.
template <class Spoil>
void ExpectDroppedEqualsAbsent(const std::vector<int64_t>& targets, const std::set<int64_t>& bad, Spoil spoil) {
  ASSERT_EQ(g_sa.Init(*sharp::testing::BiasedFixtureBlob()), Status::kOk);
  ASSERT_EQ(g_sa2.Init(*sharp::testing::BiasedFixtureBlob()), Status::kOk);
  for (int end : {10, 20, 30}) {
    MakeWorld(&g_scene, end, targets);
    const bool spoiled = end >= 20;  // a good first step, then two spoiled ones (streaming)
    if (spoiled) spoil(&g_scene);
    MakeWorld(&g_scene2, end, targets, spoiled ? bad : std::set<int64_t>{});
    ASSERT_EQ(g_sa.Step(g_scene, &g_r), Status::kOk);
    ASSERT_EQ(g_sa2.Step(g_scene2, &g_r2), Status::kOk);
    ASSERT_EQ(g_r.num_dropped, spoiled ? static_cast<int>(bad.size()) : 0);
    int i = 0;
    for (int64_t id : bad) {  // input order = id order in this world
      if (spoiled) EXPECT_EQ(g_r.dropped_track_ids[i++], id);
    }
    EXPECT_EQ(g_r2.num_dropped, 0);
    for (int t = 0; t < g_r.num_targets; ++t) {
      EXPECT_EQ(g_r.targets[t].status, Status::kOk) << StatusName(g_r.targets[t].status);
      EXPECT_TRUE(SameRow(g_r.targets[t], g_r2.targets[t])) << "target " << targets[t] << " at end " << end;
      EXPECT_FALSE(g_r.targets[t].new_stream && end > 10);
    }
  }
}

TEST(HardeningContainment, BadNonTargetIsDroppedAndNamedTargetsPredictedAsIfAbsent) {
  REQUIRE_SA_BLOB();
  (void)blob;
  // NaN in an old frame of 103, an Inf velocity of 105.
  ExpectDroppedEqualsAbsent({101, 102, 104}, {103, 105}, [](SceneInput* s) {
    FindTrack(s, 103)->frames[2].x = kNan;
    FindTrack(s, 105)->frames[kNow].vx = std::numeric_limits<double>::infinity();
  });
  // Finite but implausible: the oldest frame of 103 at 1e38 m (the case:
  // it overflowed the model for every target that saw 103), a 50 m jump of 107.
  ExpectDroppedEqualsAbsent({101, 102}, {103, 107}, [](SceneInput* s) {
    FindTrack(s, 103)->frames[0].x = 1e38;
    FindTrack(s, 107)->frames[5].y += 50.0;
  });
}

TEST(HardeningContainment, BadTargetGetsItsRowOthersArePredicted) {
  REQUIRE_SA_BLOB();
  ASSERT_EQ(g_sa.Init(*blob), Status::kOk);
  for (int end : {10, 20}) {
    MakeWorld(&g_scene, end, {101, 102, 104});
    ASSERT_EQ(g_sa.Step(g_scene, &g_r), Status::kOk);
  }
  const int slot = g_sa.FindSlot(102);
  ASSERT_GE(slot, 0);
  std::vector<uint8_t> before(sizeof(SaEngine::State));
  std::memcpy(before.data(), g_sa.slot_state(slot), before.size());
  const sharp::engine::WorldSlot slot_before = g_sa.slot(slot);

  MakeWorld(&g_scene, 30, {101, 102, 104});
  FindTrack(&g_scene, 102)->frames[kNow].x = 1e18;  // the focal track jumping by 1e18 m
  ASSERT_EQ(g_sa.Step(g_scene, &g_r), Status::kOk);
  EXPECT_EQ(g_r.targets[1].status, Status::kSceneBadTrack);
  EXPECT_TRUE(std::isnan(g_r.targets[1].trajectories[0][0][0]));
  EXPECT_EQ(g_r.targets[1].num_others, 0);
  EXPECT_EQ(g_r.targets[1].slot, slot);
  ASSERT_EQ(g_r.num_dropped, 1);
  EXPECT_EQ(g_r.dropped_track_ids[0], 102);
  for (int t : {0, 2}) {
    EXPECT_EQ(g_r.targets[t].status, Status::kOk);
    for (int j = 0; j < g_r.targets[t].num_others; ++j) EXPECT_NE(g_r.targets[t].other_track_ids[j], 102);
  }
  EXPECT_EQ(std::memcmp(before.data(), g_sa.slot_state(slot), before.size()), 0) << "102's stream changed";
  EXPECT_EQ(g_sa.slot(slot).last_step_s, slot_before.last_step_s);
  // 102 comes back sane: its stream continues.
  MakeWorld(&g_scene, 40, {101, 102, 104});
  ASSERT_EQ(g_sa.Step(g_scene, &g_r), Status::kOk);
  for (int t = 0; t < 3; ++t) {
    EXPECT_EQ(g_r.targets[t].status, Status::kOk);
    EXPECT_FALSE(g_r.targets[t].new_stream);
  }
}

TEST(HardeningContainment, ValuesOnTheLimitsAreAccepted) {
  REQUIRE_SA_BLOB();
  ASSERT_EQ(g_sa.Init(*blob), Status::kOk);
  using sharp::scene::kMaxSpeedMps;
  MakeWorld(&g_scene, 30, {101});
  // 103: speed exactly 100 m/s; a displacement of exactly 10 m over one frame
  // and 20 m over a gap of two frames (an invalid frame between).
  sharp::scene::Track* t = FindTrack(&g_scene, 103);
  t->frames[kNow].vx = 0.0;
  t->frames[kNow].vy = kMaxSpeedMps;
  for (int k = 0; k < sharp::scene::kHistoryFrames; ++k) {
    t->frames[k].x = 4800.0 + 10.0 * k;  // exact in float32 (integers)
    t->frames[k].y = -1930.0;
  }
  t->frames[3].valid = false;
  t->frames[4].x = t->frames[2].x + 20.0;
  for (int k = 5; k < sharp::scene::kHistoryFrames; ++k) t->frames[k].x = t->frames[4].x + 10.0 * (k - 4);
  // A lane point on the coordinate limit (far outside every box).
  g_scene.lanes[30].centerline[0][0] = sharp::scene::kMaxWorldCoordinateM;
  ASSERT_EQ(g_sa.Step(g_scene, &g_r), Status::kOk);
  EXPECT_EQ(g_r.num_dropped, 0);
  EXPECT_EQ(g_r.targets[0].status, Status::kOk);
  // Just beyond: 103 is dropped.
  MakeWorld(&g_scene2, 40, {101});
  g_scene2.tracks[2] = *t;
  g_scene2.tracks[2].frames[9].x += 0.01;
  g_scene2.time_s = 4.0;
  ASSERT_EQ(g_sa.Step(g_scene2, &g_r), Status::kOk);
  ASSERT_EQ(g_r.num_dropped, 1);
  EXPECT_EQ(g_r.dropped_track_ids[0], 103);
  MakeWorld(&g_scene, 50, {101});
  g_scene.lanes[30].centerline[0][0] = std::nextafter(sharp::scene::kMaxWorldCoordinateM, 2e6);
  EXPECT_EQ(g_sa.Step(g_scene, &g_r), Status::kSceneLaneOutOfRange);
  EXPECT_EQ(g_r.num_targets, 0);
}

// ---------------------------------------------------------------- multi agent

TEST(HardeningContainment, MultiAgentBadContextTrackDroppedBadRowRefuses) {
  REQUIRE_MA_BLOB();
  ASSERT_EQ(g_ma.Init(*blob), Status::kOk);
  ASSERT_EQ(g_ma2.Init(*blob), Status::kOk);
  for (int end : {10, 20, 30}) {
    MakeWorld(&g_scene, end, {101, 102});
    MakeWorld(&g_scene2, end, {101, 102}, end >= 20 ? std::set<int64_t>{103} : std::set<int64_t>{});
    if (end >= 20) FindTrack(&g_scene, 103)->frames[0].x = 1e38;
    ASSERT_EQ(g_ma.Step(g_scene, &g_mr), Status::kOk);
    ASSERT_EQ(g_ma2.Step(g_scene2, &g_mr2), Status::kOk);
    ASSERT_EQ(g_mr.num_dropped, end >= 20 ? 1 : 0);
    if (end >= 20) EXPECT_EQ(g_mr.dropped_track_ids[0], 103);
    for (int k = 0; k < MaEngine::kK; ++k) {
      EXPECT_EQ(std::memcmp(g_mr.worlds[k].trajectories, g_mr2.worlds[k].trajectories,
                            sizeof(double) * MaEngine::kTf * 2 * 2),
                0);
      EXPECT_EQ(g_mr.worlds[k].probability, g_mr2.worlds[k].probability);
    }
  }
  // A bad row: the step is refused (rows are never dropped), nothing changes.
  const double t_before = g_ma.previous_time_s();
  std::vector<uint8_t> before(sizeof(MaEngine::State));
  std::memcpy(before.data(), g_ma.slot_state(g_ma.FindSlot(102)), before.size());
  MakeWorld(&g_scene, 40, {101, 102});
  FindTrack(&g_scene, 102)->frames[4].vy = 1e30;
  EXPECT_EQ(g_ma.Step(g_scene, &g_mr), Status::kSceneBadTrack);
  EXPECT_EQ(g_mr.bad_row, 1);
  EXPECT_EQ(g_mr.rows[1].status, Status::kSceneBadTrack);
  EXPECT_EQ(g_mr.rows[0].status, Status::kOk);
  ASSERT_EQ(g_mr.num_dropped, 1);
  EXPECT_EQ(g_mr.dropped_track_ids[0], 102);
  EXPECT_EQ(g_ma.previous_time_s(), t_before);
  EXPECT_EQ(std::memcmp(before.data(), g_ma.slot_state(g_ma.FindSlot(102)), before.size()), 0);
  MakeWorld(&g_scene, 40, {101, 102});
  ASSERT_EQ(g_ma.Step(g_scene, &g_mr), Status::kOk);
  for (int r = 0; r < 2; ++r) EXPECT_FALSE(g_mr.rows[r].new_stream);
}

// ---------------------------------------------------------------- finite-output check

using ModelCfg = sharp::Av2EngineConfig<16, 32, true, 2>;
using MaModelCfg = sharp::Av2MaEngineConfig<16, 32, 2, true, 2>;

// The model input of `id` in the world's window ending at end_step.
template <class Cfg>
void Input(int end_step, int64_t id, sharp::ModelInput<Cfg>* in) {
  static sharp::scene::PreparedScene prepared;
  static sharp::scene::PreprocessScratch scratch;
  static sharp::scene::PreprocessInfo<Cfg> info;
  MakeWorld(&g_scene, end_step, {id});
  ASSERT_EQ(sharp::scene::PrepareScene(g_scene, prepared), Status::kOk);
  ASSERT_EQ(sharp::scene::PreprocessTarget(prepared, id, scratch, *in, info), Status::kOk);
}

// Finite values the model's input check accepts, far beyond anything the
// engines let through: the agent encoder's normalisation overflows.
template <class Cfg>
void Overflow(sharp::ModelInput<Cfg>* in) {
  for (int t = 1; t < Cfg::kHistorySteps; ++t) in->x_positions_diff[0][t][0] = (t % 2 ? 3e38f : -3e38f);
}

TEST(HardeningFiniteOutput, SingleAgentModelRefusesAndKeepsTheStream) {
  REQUIRE_SA_BLOB();
  using Model = sharp::SharpModel<ModelCfg>;
  auto a = std::make_unique<Model>(), b = std::make_unique<Model>();
  auto in = std::make_unique<sharp::ModelInput<ModelCfg>>();
  auto out = std::make_unique<sharp::ModelOutput<ModelCfg>>();
  auto out2 = std::make_unique<sharp::ModelOutput<ModelCfg>>();
  ASSERT_EQ(a->Init(*blob), Status::kOk);
  ASSERT_EQ(b->Init(*blob), Status::kOk);
  Input(10, 101, in.get());
  ASSERT_EQ(a->Step(0, *in, out.get()), Status::kOk);
  ASSERT_EQ(b->Step(0, *in, out2.get()), Status::kOk);

  // Streaming step that overflows: status, output and memory untouched.
  Input(20, 101, in.get());
  Overflow(in.get());
  std::vector<uint8_t> state(sizeof(Model::State)), output(sizeof(*out));
  std::memcpy(state.data(), a->stream_state(0), state.size());
  std::memcpy(output.data(), out.get(), output.size());
  EXPECT_EQ(a->Step(0, *in, out.get()), Status::kStepNonFiniteOutput);
  EXPECT_EQ(std::memcmp(state.data(), a->stream_state(0), state.size()), 0) << "memory written";
  EXPECT_EQ(std::memcmp(output.data(), out.get(), output.size()), 0) << "output written";
  // A first step that overflows, and StepMany.
  EXPECT_EQ(a->Step(1, *in, out.get()), Status::kStepNonFiniteOutput);
  EXPECT_FALSE(a->stream_state(1)->has_previous);
  Model::StepRequest req[1];
  req[0].stream = 0;
  req[0].input = in.get();
  req[0].output = out.get();
  EXPECT_EQ(a->StepMany(req, 1), Status::kStepNonFiniteOutput);
  EXPECT_EQ(req[0].status, Status::kStepNonFiniteOutput);
  EXPECT_EQ(std::memcmp(state.data(), a->stream_state(0), state.size()), 0);

  // The next normal step equals that of a stream that never saw the bad steps.
  Input(30, 101, in.get());
  ASSERT_EQ(a->Step(0, *in, out.get()), Status::kOk);
  ASSERT_EQ(b->Step(0, *in, out2.get()), Status::kOk);
  EXPECT_EQ(std::memcmp(out.get(), out2.get(), sizeof(*out)), 0);
  EXPECT_EQ(std::memcmp(a->stream_state(0), b->stream_state(0), sizeof(Model::State)), 0);
  EXPECT_TRUE(AllFinite(&out->y_hat[0][0][0], sizeof out->y_hat / sizeof(float)));
}

TEST(HardeningFiniteOutput, MultiAgentModelRefusesAndResetsTheRows) {
  REQUIRE_MA_BLOB();
  const sharp::WeightBlob* ma = MaFixtureBlob(MaModelCfg::kModel);
  ASSERT_NE(ma, nullptr);
  using Model = sharp::MultiAgentModel<MaModelCfg>;
  auto m = std::make_unique<Model>();
  auto in0 = std::make_unique<sharp::ModelInput<MaModelCfg>>();
  auto in1 = std::make_unique<sharp::ModelInput<MaModelCfg>>();
  auto out = std::make_unique<sharp::MultiAgentOutput<MaModelCfg>>();
  ASSERT_EQ(m->Init(*ma), Status::kOk);
  const int streams[2] = {0, 1};
  const sharp::ModelInput<MaModelCfg>* rows[2] = {in0.get(), in1.get()};
  Input(10, 101, in0.get());
  Input(10, 102, in1.get());
  ASSERT_EQ(m->Step(streams, rows, 2, out.get()), Status::kOk);
  ASSERT_TRUE(m->stream_state(0)->has_previous && m->stream_state(1)->has_previous);

  Input(20, 101, in0.get());
  Input(20, 102, in1.get());
  Overflow(in1.get());
  std::vector<uint8_t> output(sizeof(*out));
  std::memcpy(output.data(), out.get(), output.size());
  EXPECT_EQ(m->Step(streams, rows, 2, out.get()), Status::kStepNonFiniteOutput);
  EXPECT_EQ(m->bad_row(), 1);
  EXPECT_EQ(std::memcmp(output.data(), out.get(), output.size()), 0) << "output written";
  EXPECT_FALSE(m->stream_state(0)->has_previous) << "row 0's stream not reset";
  EXPECT_FALSE(m->stream_state(1)->has_previous) << "row 1's stream not reset";

  // Both rows start afresh and are finite.
  Input(30, 101, in0.get());
  Input(30, 102, in1.get());
  ASSERT_EQ(m->Step(streams, rows, 2, out.get()), Status::kOk);
  EXPECT_TRUE(AllFinite(&out->world_y_hat[0][0][0][0], sizeof out->world_y_hat / sizeof(float)));
}

}  // namespace
