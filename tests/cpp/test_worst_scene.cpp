// The worst scene (sharp/engine/worst_scene.h) and the profiling call that
// fills every target set (SetProfileFullTargetSets, engine_core.h and
// sharp_model.h): every target of the worst scene keeps the model's capacity,
// the call makes every set hold every token and changes nothing while off.
//
// Weights: $SHARP_TESTDATA/rt_seed1.bin and rt_ma_seed4.bin (make_test_blobs).
#include <gtest/gtest.h>

#include <cstring>

#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine/worst_scene.h"
#include "sharp/engine_config.h"
#include "sharp/model/sharp_model.h"
#include "sharp/scene/preprocess.h"
#include "support/fixture_blobs.h"
#include "support/hardening_world.h"

namespace {

using sharp::Status;
using sharp::engine::MakeWorstScene;
using sharp::scene::SceneInput;

using WorldCfg = sharp::Av2WorldDefault;
using MaCfg = sharp::Av2MaDefault;
using ModelCfg = sharp::Av2Default;
constexpr int kTokens = ModelCfg::kMaxAgents + ModelCfg::kMaxLanes;

// Large objects: static storage.
SceneInput g_scene;
sharp::scene::PreparedScene g_prepared;
sharp::scene::PreprocessScratch g_scratch;
sharp::ModelInput<ModelCfg> g_input;
sharp::scene::PreprocessInfo<ModelCfg> g_info;
sharp::SharpModel<ModelCfg> g_model;
sharp::ModelOutput<ModelCfg> g_output;
sharp::StepTrace<ModelCfg> g_trace;
sharp::engine::WorldEngine<WorldCfg> g_world[2];
sharp::engine::WorldStepResult<WorldCfg, 16> g_world_result[2];
sharp::engine::MultiAgentWorldEngine<MaCfg> g_ma;
sharp::engine::MultiAgentStepResult<MaCfg> g_ma_result;

TEST(WorstScene, SizesFollowTheConfiguration) {
  EXPECT_EQ(sharp::engine::WorstWorldTargets<WorldCfg>(), 16);
  EXPECT_EQ(sharp::engine::WorstMultiAgentRows<MaCfg>(), 8);
  MakeWorstScene(16, 1, 1.0, &g_scene);
  EXPECT_EQ(g_scene.num_tracks, sharp::scene::kMaxTracks);
  EXPECT_EQ(g_scene.num_lanes, sharp::scene::kMaxLanes);
  EXPECT_EQ(g_scene.num_targets, 16);
}

// Every target of the worst scene, for two seeds and the widest radius that
// keeps every token: every track and lane passes the official rules (no
// outlier), the model keeps its capacity, and nothing is dropped.
TEST(WorstScene, EveryTargetKeepsTheModelsCapacity) {
  for (const double radius : {sharp::engine::kWorstSceneRadiusM, 50.0}) {
    for (uint64_t seed : {1u, 2u}) {
      MakeWorstScene(16, seed, 3.0, &g_scene, radius);
      ASSERT_EQ(sharp::scene::PrepareScene(g_scene, g_prepared), Status::kOk);
      EXPECT_EQ(g_prepared.num_dropped, 0);
      for (int t = 0; t < g_scene.num_targets; ++t) {
        ASSERT_EQ(sharp::scene::PreprocessTarget(g_prepared, g_scene.target_ids[t], g_scratch, g_input, g_info),
                  Status::kOk);
        EXPECT_EQ(g_info.official_num_agents, sharp::scene::kMaxTracks) << "radius " << radius << " target " << t;
        EXPECT_EQ(g_info.official_num_lanes, sharp::scene::kMaxLanes) << "radius " << radius << " target " << t;
        EXPECT_EQ(g_info.num_outliers, 0);
        EXPECT_EQ(g_input.num_agents, ModelCfg::kMaxAgents);
        EXPECT_EQ(g_input.num_lanes, ModelCfg::kMaxLanes);
      }
    }
  }
}

// The model with the profiling call: every set of a streaming step holds all
// 320 tokens, also where the geometry gives fewer (radius 50 m).
TEST(WorstScene, ProfileFullTargetSetsFillsEverySet) {
  const sharp::WeightBlob* blob = sharp::testing::BiasedFixtureBlob();
  SHARP_REQUIRE_FIXTURE_BLOB(blob);
  ASSERT_EQ(g_model.Init(*blob), Status::kOk);
  for (const bool full : {false, true}) {
    g_model.SetProfileFullTargetSets(full);
    g_model.ResetStream(0);
    for (int step = 0; step < 2; ++step) {
      MakeWorstScene(1, 7 + step, 1.0 + step, &g_scene, 50.0);
      ASSERT_EQ(sharp::scene::PrepareScene(g_scene, g_prepared), Status::kOk);
      ASSERT_EQ(sharp::scene::PreprocessTarget(g_prepared, g_scene.target_ids[0], g_scratch, g_input, g_info),
                Status::kOk);
      ASSERT_EQ(g_model.Step(0, g_input, &g_output, &g_trace), Status::kOk);
    }
    int smallest = kTokens;
    for (int k = 0; k < ModelCfg::kNumModes; ++k) {
      smallest = g_trace.target_count[k] < smallest ? g_trace.target_count[k] : smallest;
    }
    if (full) {
      EXPECT_EQ(smallest, kTokens);
    } else {
      EXPECT_LT(smallest, kTokens) << "the geometry alone should not fill every set at 50 m";
    }
  }
  g_model.SetProfileFullTargetSets(false);
}

// WorldEngine: the call survives Init, changes no first step, and changes the
// streaming predictions (its sets are not the model's); every row kept 320 tokens.
TEST(WorstScene, WorldEngineProfileCall) {
  const sharp::WeightBlob* blob = sharp::testing::BiasedFixtureBlob();
  SHARP_REQUIRE_FIXTURE_BLOB(blob);
  g_world[1].SetProfileFullTargetSets(true);
  for (auto& e : g_world) ASSERT_EQ(e.Init(*blob), Status::kOk);
  EXPECT_FALSE(g_world[0].profile_full_target_sets());
  EXPECT_TRUE(g_world[1].profile_full_target_sets());
  for (int step = 0; step < 2; ++step) {
    MakeWorstScene(2, 1 + step, 1.0 + step, &g_scene, 50.0);
    for (int e = 0; e < 2; ++e) {
      ASSERT_EQ(g_world[e].Step(g_scene, &g_world_result[e]), Status::kOk);
      for (int t = 0; t < 2; ++t) {
        ASSERT_EQ(g_world_result[e].targets[t].status, Status::kOk);
        const auto* st = g_world[e].slot_state(g_world[e].FindSlot(g_scene.target_ids[t]));
        ASSERT_NE(st, nullptr);
        EXPECT_EQ(st->num_tokens, kTokens);
      }
    }
    const bool same = std::memcmp(g_world_result[0].targets[0].trajectories, g_world_result[1].targets[0].trajectories,
                                  sizeof g_world_result[0].targets[0].trajectories) == 0;
    EXPECT_EQ(same, step == 0) << "step " << step;
  }
}

// MultiAgentWorldEngine: 8 rows of the worst scene, first and streaming, with the call.
TEST(WorstScene, MultiAgentEngineProfileCall) {
  const sharp::WeightBlob* blob = sharp::testing::hardening::MaFixtureBlob(MaCfg::kModel);
  if (blob == nullptr) GTEST_SKIP() << "SHARP_TESTDATA/rt_ma_seed4.bin not available";
  ASSERT_EQ(g_ma.Init(*blob), Status::kOk);
  g_ma.SetProfileFullTargetSets(true);
  EXPECT_TRUE(g_ma.model().profile_full_target_sets());
  const int rows = sharp::engine::WorstMultiAgentRows<MaCfg>();
  for (int step = 0; step < 2; ++step) {
    MakeWorstScene(rows, 3 + step, 1.0 + step, &g_scene);
    ASSERT_EQ(g_ma.Step(g_scene, &g_ma_result), Status::kOk);
    ASSERT_EQ(g_ma_result.num_rows, rows);
    for (int r = 0; r < rows; ++r) {
      const auto* st = g_ma.slot_state(g_ma.FindSlot(g_scene.target_ids[r]));
      ASSERT_NE(st, nullptr);
      EXPECT_EQ(st->num_tokens, kTokens);
    }
  }
}

}  // namespace
