// Defined recovery from clock faults (step_clock.h): an
// implausible timestamp (|time_s| > kMaxTimeS, a jump of more than
// max_time_jump_s, a step backwards) is refused with a status and changes
// nothing, so the true clock that follows keeps predicting, every stream
// continuing; a real discontinuity is refused until the integrator calls
// Reset(), after which the engine predicts again (fresh streams). For the
// single-agent and the multi-agent engine.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/step_clock.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "support/fixture_blobs.h"
#include "support/hardening_world.h"

namespace {

using sharp::Status;
using sharp::StatusName;
using sharp::scene::SceneInput;
using namespace sharp::testing::hardening;

using SaCfg = sharp::Av2EngineConfig<8, 16, true, 3>;
using SaEngine = sharp::engine::WorldEngine<SaCfg>;
using SaResult = sharp::engine::WorldStepResult<SaCfg, 2>;
using MaCfg = sharp::Av2MaEngineConfig<8, 16, 2, true, 3>;
using MaEngine = sharp::engine::MultiAgentWorldEngine<MaCfg>;
using MaResult = sharp::engine::MultiAgentStepResult<MaCfg>;

SaEngine g_sa;
MaEngine g_ma;
SceneInput g_scene;
SaResult g_r;
MaResult g_mr;

const std::vector<int64_t> kTargets = {101, 102};

// Everything a step may change: every stream, slot, spare and the clock.
template <class Engine>
std::vector<uint8_t> EngineBytes(const Engine& e) {
  std::vector<uint8_t> out;
  auto append = [&out](const void* p, size_t n) {
    const uint8_t* b = static_cast<const uint8_t*>(p);
    out.insert(out.end(), b, b + n);
  };
  for (int i = 0; i < Engine::kModelStreams; ++i) append(e.model().stream_state(i), sizeof(typename Engine::State));
  for (int i = 0; i < Engine::kSlots; ++i) append(&e.slot(i), sizeof(sharp::engine::WorldSlot));
  const uint8_t has = e.has_previous_step();
  const double t = e.previous_time_s();
  append(&has, 1);
  append(&t, sizeof t);
  return out;
}

// A step of the world at time t (window geometry fixed); status of the step.
Status SaStep(double t) {
  MakeWorld(&g_scene, 30, kTargets);
  g_scene.time_s = t;
  return g_sa.Step(g_scene, &g_r);
}
Status MaStep(double t) {
  MakeWorld(&g_scene, 30, kTargets);
  g_scene.time_s = t;
  return g_ma.Step(g_scene, &g_mr);
}

void ExpectSaPredicts(bool new_streams, const char* where) {
  ASSERT_EQ(g_r.status, Status::kOk) << where;
  for (int t = 0; t < g_r.num_targets; ++t) {
    EXPECT_EQ(g_r.targets[t].status, Status::kOk) << where;
    EXPECT_EQ(g_r.targets[t].new_stream, new_streams) << where;
    EXPECT_TRUE(AllFinite(&g_r.targets[t].trajectories[0][0][0], SaEngine::kK * SaEngine::kTf * 2)) << where;
  }
}

void ExpectSaRefused(double t, Status want) {
  const std::vector<uint8_t> before = EngineBytes(g_sa);
  EXPECT_EQ(SaStep(t), want) << "time " << t << ": " << StatusName(g_r.status);
  EXPECT_EQ(g_r.num_targets, 0);
  EXPECT_TRUE(EngineBytes(g_sa) == before) << "time " << t << " changed the engine";
}

TEST(HardeningClock, GlitchesAreRefusedAndTheTrueClockKeepsPredicting) {
  const sharp::WeightBlob* blob = sharp::testing::BiasedFixtureBlob();
  SHARP_REQUIRE_FIXTURE_BLOB(blob);
  ASSERT_EQ(g_sa.Init(*blob), Status::kOk);
  ASSERT_EQ(SaStep(1.0), Status::kOk);
  ExpectSaPredicts(true, "t = 1");
  ASSERT_EQ(SaStep(2.0), Status::kOk);
  ExpectSaPredicts(false, "t = 2");
  // The glitches: 1e30 (the float32 clock no longer resolves a frame),
  // a jump to +100 s, and also a step back and NaN.
  ExpectSaRefused(1e30, Status::kSceneTimeOutOfRange);
  ASSERT_EQ(SaStep(3.0), Status::kOk);
  ExpectSaPredicts(false, "t = 3 after 1e30");
  ExpectSaRefused(103.0, Status::kEngineClockJump);
  ASSERT_EQ(SaStep(4.0), Status::kOk);
  ExpectSaPredicts(false, "t = 4 after +100 s");
  ExpectSaRefused(0.5, Status::kStepTimestampNotIncreasing);
  ExpectSaRefused(std::numeric_limits<double>::quiet_NaN(), Status::kSceneNonFinite);
  ExpectSaRefused(-1e30, Status::kSceneTimeOutOfRange);
  ASSERT_EQ(SaStep(5.0), Status::kOk);
  ExpectSaPredicts(false, "t = 5 after a step back");
  // Within the jump limit: accepted (60 s); the streams are then stale and restart.
  ASSERT_EQ(SaStep(65.0), Status::kOk);
  ExpectSaPredicts(true, "t = 65 (a 60 s gap)");
}

TEST(HardeningClock, RealDiscontinuityNeedsResetThenPredicts) {
  const sharp::WeightBlob* blob = sharp::testing::BiasedFixtureBlob();
  SHARP_REQUIRE_FIXTURE_BLOB(blob);
  ASSERT_EQ(g_sa.Init(*blob), Status::kOk);
  for (double t : {1.0, 2.0, 3.0}) ASSERT_EQ(SaStep(t), Status::kOk);
  // The time source restarted at 0: every step is refused, nothing changes...
  for (double t : {0.5, 1.5, 2.5}) ExpectSaRefused(t, Status::kStepTimestampNotIncreasing);
  // ...until Reset(): the weights stay, streams, slots and clock restart.
  g_sa.Reset();
  EXPECT_FALSE(g_sa.has_previous_step());
  for (int i = 0; i < SaEngine::kSlots; ++i) EXPECT_FALSE(g_sa.slot(i).used);
  ASSERT_EQ(SaStep(0.5), Status::kOk);
  ExpectSaPredicts(true, "after Reset");
  ASSERT_EQ(SaStep(1.5), Status::kOk);
  ExpectSaPredicts(false, "after Reset, streaming");
  // A real jump forward (the vehicle woke up after 10 minutes): the same.
  ExpectSaRefused(601.5, Status::kEngineClockJump);
  ExpectSaRefused(602.5, Status::kEngineClockJump);
  g_sa.Reset();
  ASSERT_EQ(SaStep(601.5), Status::kOk);
  ExpectSaPredicts(true, "after the jump and Reset");
}

TEST(HardeningClock, LimitsAndOptions) {
  const sharp::WeightBlob* blob = sharp::testing::BiasedFixtureBlob();
  SHARP_REQUIRE_FIXTURE_BLOB(blob);
  using sharp::scene::kMaxTimeS;
  // kMaxTimeS itself is accepted, the next double is not (also negative).
  ASSERT_EQ(g_sa.Init(*blob), Status::kOk);
  EXPECT_EQ(SaStep(-kMaxTimeS), Status::kOk);
  g_sa.Reset();
  ExpectSaRefused(std::nextafter(kMaxTimeS, 1e300), Status::kSceneTimeOutOfRange);
  ExpectSaRefused(-std::nextafter(kMaxTimeS, 1e300), Status::kSceneTimeOutOfRange);
  EXPECT_EQ(SaStep(kMaxTimeS - 1.0), Status::kOk);
  EXPECT_EQ(SaStep(kMaxTimeS), Status::kOk);
  ExpectSaPredicts(false, "at kMaxTimeS");
  // float32 resolves 1/128 s there: a frame is still resolved.
  EXPECT_EQ(kMaxTimeS - static_cast<double>(std::nextafter(static_cast<float>(kMaxTimeS), 0.0f)), 1.0 / 128);

  // max_time_jump_s: its range, and a larger value accepts a larger jump.
  sharp::engine::WorldEngineOptions o;
  for (double bad : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(), 2.0 * kMaxTimeS + 1.0}) {
    o.max_time_jump_s = bad;
    EXPECT_EQ(g_sa.Init(*blob, o), Status::kEngineBadOptions) << bad;
  }
  o.max_time_jump_s = 200.0;
  ASSERT_EQ(g_sa.Init(*blob, o), Status::kOk);
  ASSERT_EQ(SaStep(1.0), Status::kOk);
  EXPECT_EQ(SaStep(101.0), Status::kOk);
  ExpectSaRefused(302.0, Status::kEngineClockJump);
  o.max_time_jump_s = 0.5;  // smaller than a step: every 1 s step is a jump
  ASSERT_EQ(g_sa.Init(*blob, o), Status::kOk);
  ASSERT_EQ(SaStep(1.0), Status::kOk);
  ExpectSaRefused(2.0, Status::kEngineClockJump);
  EXPECT_EQ(SaStep(1.5), Status::kOk);

  sharp::engine::MultiAgentEngineOptions mo;
  mo.max_time_jump_s = 0.0;
  const sharp::WeightBlob* ma = MaFixtureBlob(MaCfg::kModel);
  if (ma != nullptr) EXPECT_EQ(g_ma.Init(*ma, mo), Status::kEngineBadOptions);
}

TEST(HardeningClock, MultiAgentGlitchesAreRefusedAndResetRecovers) {
  const sharp::WeightBlob* blob = MaFixtureBlob(MaCfg::kModel);
  if (blob == nullptr) GTEST_SKIP() << "SHARP_TESTDATA/rt_ma_seed4.bin not available";
  ASSERT_EQ(g_ma.Init(*blob), Status::kOk);
  ASSERT_EQ(MaStep(1.0), Status::kOk);
  ASSERT_EQ(MaStep(2.0), Status::kOk);
  for (double glitch : {1e30, 102.0, 0.5}) {
    const std::vector<uint8_t> before = EngineBytes(g_ma);
    const Status want = glitch == 1e30    ? Status::kSceneTimeOutOfRange
                        : glitch == 102.0 ? Status::kEngineClockJump
                                          : Status::kStepTimestampNotIncreasing;
    EXPECT_EQ(MaStep(glitch), want) << glitch;
    EXPECT_EQ(g_mr.num_rows, 0);
    EXPECT_TRUE(std::isnan(g_mr.worlds[0].probability));
    EXPECT_TRUE(EngineBytes(g_ma) == before) << glitch;
  }
  ASSERT_EQ(MaStep(3.0), Status::kOk);
  for (int r = 0; r < 2; ++r) EXPECT_FALSE(g_mr.rows[r].new_stream);
  EXPECT_TRUE(std::isfinite(g_mr.worlds[0].probability));
  // Real discontinuity: refused until Reset.
  EXPECT_EQ(MaStep(1.0), Status::kStepTimestampNotIncreasing);
  g_ma.Reset();
  ASSERT_EQ(MaStep(1.0), Status::kOk);
  for (int r = 0; r < 2; ++r) EXPECT_TRUE(g_mr.rows[r].new_stream);
}

}  // namespace
