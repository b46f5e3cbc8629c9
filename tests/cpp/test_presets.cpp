// Presets (sharp/engine_config.h): AV1, nuScenes and a custom size set
// (D = 64, 4 heads, K = 4, depths 2/2/1/1 over AV2 data) run the same engine.
// Per preset: the compiled ModelConfig equals the official one, the blob of
// another preset is refused with kBlobSizeMismatch, and over a multi-step
// stream at the default capacity the engine allocates nothing after Init,
// gives the same bits on 1 and 2 workers and on a rerun from the single-file
// panel form, and a rejected step changes nothing. Parity with the reference:
// tests/python/test_preset_parity.py. Blobs: $SHARP_TESTDATA/rt_av1_seed21.bin,
// rt_nus_seed22.bin, rt_custom_seed23.bin and their .single.bin
// (tests/make_test_blobs.sh).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>

#include "sharp/blob/blob_loader.h"
#include "sharp/engine_config.h"
#include "sharp/model/model_io.h"
#include "sharp/model/sharp_model.h"
#include "sharp/parallel.h"
#include "sharp_platform/file.h"
#include "sharp_platform/worker_pool.h"
#include "support/alloc_counter.h"

namespace sharp {
namespace {

using CustomSmallModel = CustomModel<Av2Model, 64, 4, 4, 2, 2, 1, 1>;
using CustomSmallDefault = EngineConfig<CustomSmallModel, Capacity<64, 256>>;

#define EXPECT_STATUS(expr, want) EXPECT_STREQ(StatusName(expr), StatusName(want))
#define ASSERT_STATUS(expr, want) ASSERT_STREQ(StatusName(expr), StatusName(want))

bool SameConfig(const ModelConfig& a, const ModelConfig& b) {
  return std::strcmp(a.preset, b.preset) == 0 && a.embed_dim == b.embed_dim && a.num_heads == b.num_heads &&
         a.mlp_hidden == b.mlp_hidden && a.num_modes == b.num_modes && a.future_steps == b.future_steps &&
         a.history_steps == b.history_steps && a.actor_types == b.actor_types &&
         a.hist_features == b.hist_features && a.pose_features == b.pose_features &&
         a.lane_points == b.lane_points && a.encoder_depth == b.encoder_depth &&
         a.decoder_depth == b.decoder_depth && a.target_depth == b.target_depth &&
         a.interaction_depth == b.interaction_depth && a.target_offset == b.target_offset &&
         a.biased_interaction == b.biased_interaction && a.multi_agent == b.multi_agent &&
         std::memcmp(&a.frame_rate, &b.frame_rate, sizeof(double)) == 0 &&
         std::memcmp(&a.radius, &b.radius, sizeof(double)) == 0;
}

TEST(PresetConfigTest, CompiledConfigsEqualTheOfficialOnes) {
  EXPECT_TRUE(SameConfig(Av2Default::kModel, kAv2ModelConfig));
  EXPECT_TRUE(SameConfig(Av2EngineConfig<64, 256, false>::kModel, kAv2UnbiasedModelConfig));
  EXPECT_TRUE(SameConfig(Av2MaDefault::kModel, kAv2MaModelConfig));
  EXPECT_TRUE(SameConfig(Av1Default::kModel, kAv1ModelConfig));
  EXPECT_TRUE(SameConfig(NuscenesDefault::kModel, kNuscenesModelConfig));
  EXPECT_STREQ(CustomSmallDefault::kModel.preset, "custom");
  EXPECT_EQ(CustomSmallDefault::kModel.embed_dim, 64);
  EXPECT_EQ(CustomSmallDefault::kModel.mlp_hidden, 256);
  EXPECT_EQ(CustomSmallDefault::kModel.encoder_depth, 2);
  EXPECT_EQ(CustomSmallDefault::kModel.interaction_depth, 1);
  EXPECT_EQ(CustomSmallDefault::kModel.future_steps, 100);  // the dataset's
  // The contract the preprocessing builds on.
  static_assert(Av1Default::kPreset == Preset::kAv1 && NuscenesDefault::kPreset == Preset::kNuscenes &&
                    Av2Default::kPreset == Preset::kAv2 && CustomSmallDefault::kPreset == Preset::kCustom,
                "presets");
  static_assert(Av1Default::kHistFeatures == 4 && !Av1Default::kHasSpeedFeature && Av2Default::kHasSpeedFeature,
                "speed feature");
  static_assert(NuscenesDefault::kFrameRate == 0.5f && NuscenesDefault::kRadius == 100.0f &&
                    Av1Default::kRadius == 150.0f,
                "frame and radius");
  static_assert(sizeof(ModelInput<Av1Default>::x_angles[0]) == 20 * sizeof(float) &&
                    sizeof(ModelInput<NuscenesDefault>::x_angles[0]) == 14 * sizeof(float) &&
                    sizeof(ModelInput<Av1Default>::lane_positions[0]) == 10 * 2 * sizeof(float),
                "ModelInput follows the preset's tensors");
}

// ---------------------------------------------------------------- blobs
struct Fixture {
  platform::AlignedFile file;
  bool read = false;
};

// The fixture blob's bytes, or null when $SHARP_TESTDATA or the file is missing.
const platform::AlignedFile* FixtureFile(const char* name) {
  static Fixture slots[7];
  static const char* names[7] = {"rt_av1_seed21.bin",        "rt_nus_seed22.bin",        "rt_custom_seed23.bin",
                                 "rt_seed1.bin",             "rt_av1_seed21.single.bin", "rt_nus_seed22.single.bin",
                                 "rt_custom_seed23.single.bin"};
  for (int i = 0; i < 7; ++i) {
    if (std::strcmp(names[i], name) != 0) continue;
    if (!slots[i].read) {
      const char* dir = std::getenv("SHARP_TESTDATA");
      slots[i].read = dir != nullptr && platform::ReadFileAligned((std::string(dir) + "/" + name).c_str(), &slots[i].file);
    }
    return slots[i].read ? &slots[i].file : nullptr;
  }
  return nullptr;
}

#define REQUIRE_FILE(ptr) \
  if ((ptr) == nullptr) GTEST_SKIP() << "SHARP_TESTDATA preset blobs not available (make_test_blobs fixture)"

TEST(PresetBlobTest, EachEngineTakesOnlyItsOwnPresetsBlob) {
  const char* names[] = {"rt_seed1.bin", "rt_av1_seed21.bin", "rt_nus_seed22.bin", "rt_custom_seed23.bin"};
  const ModelConfig configs[] = {Av2Default::kModel, Av1Default::kModel, NuscenesDefault::kModel,
                                 CustomSmallDefault::kModel};
  for (int b = 0; b < 4; ++b) {
    const platform::AlignedFile* f = FixtureFile(names[b]);
    REQUIRE_FILE(f);
    for (int c = 0; c < 4; ++c) {
      SCOPED_TRACE(std::string(names[b]) + " for " + configs[c].preset);
      WeightBlob w;
      EXPECT_STATUS(LoadWeightBlob(f->data(), f->size(), configs[c], &w),
                    b == c ? Status::kOk : Status::kBlobSizeMismatch);
    }
  }
}

// ---------------------------------------------------------------- streams
// A stream in the preset's model-input space: agents that appear and leave,
// partial histories, lanes partly valid, padding rows, steps one frame-multiple
// apart with one long gap (relay indices of the preset).
template <class Cfg>
void MakeScene(int step, int agent_rows, int lane_rows, ModelInput<Cfg>* in) {
  constexpr int T = Cfg::kHistorySteps, P = Cfg::kLanePoints, A = Cfg::kAngleSteps;
  std::memset(static_cast<void*>(in), 0, sizeof(*in));
  std::mt19937 rng(4242u + static_cast<uint32_t>(step));
  auto u = [&rng]() { return static_cast<float>(rng() >> 8) * (2.0f / 16777216.0f) - 1.0f; };
  in->num_agents = agent_rows;
  in->num_lanes = lane_rows;
  int r = 0;
  for (int id = 0; id < 400 && r < agent_rows - 1; ++id) {
    const bool focal = r == 0;
    if (!focal && (id * 7 + step * 3) % 5 == 0) continue;  // absent at this step
    in->x_key_valid_mask[r] = true;
    const int first = focal ? 0 : (id + step) % T;
    for (int t = 0; t < T; ++t) {
      const bool valid = t >= first;
      in->x_valid_mask[r][t] = valid;
      const bool both = valid && t > 0 && in->x_valid_mask[r][t - 1];
      in->x_positions_diff[r][t][0] = both ? 1.2f + 0.3f * u() : 0.0f;
      in->x_positions_diff[r][t][1] = both ? 0.2f * u() : 0.0f;
      if (Cfg::kHasSpeedFeature) in->x_velocity_diff[r][t] = both ? 0.3f * u() : 0.0f;
    }
    for (int a = 0; a < A; ++a) in->x_angles[r][a] = focal ? 0.0f : 3.0f * u();
    in->x_centers[r][0] = focal ? 0.0f : 40.0f * u();
    in->x_centers[r][1] = focal ? 0.0f : 40.0f * u();
    in->x_type[r] = Cfg::kPreset == Preset::kAv1 ? 0 : id % (Cfg::kActorTypes - 1);
    in->agent_ids[r] = focal ? 0 : 1000 + id * 13;
    ++r;
  }
  int l = 0;
  for (int id = 0; id < 2000 && l < lane_rows - 1; ++id) {
    if ((id + step) % 7 == 0) continue;
    in->lane_key_valid_mask[l] = true;
    const float cx = 60.0f * u(), cy = 60.0f * u(), dx = 0.8f * u(), dy = 0.8f * u();
    for (int p = 0; p < P; ++p) {
      const bool valid = !(id % 9 == 4 && p < P / 4);
      in->lane_valid_mask[l][p] = valid;
      in->lane_positions[l][p][0] = valid ? cx + (p - P / 2) * (1.0f + dx) : 0.0f;
      in->lane_positions[l][p][1] = valid ? cy + (p - P / 2) * dy : 0.0f;
    }
    in->lane_centers[l][0] = cx;
    in->lane_centers[l][1] = cy;
    in->lane_angles[l] = 3.0f * u();
    in->lane_ids[l] = 0.37f * static_cast<float>(id) + 0.5f;
    ++l;
  }
  for (; l < lane_rows; ++l) in->lane_ids[l] = 0.2345f;
  in->origin[0] = 3000.0f + 5.0f * static_cast<float>(step);
  in->origin[1] = -800.0f + 1.0f * static_cast<float>(step);
  in->theta = 0.4f + 0.05f * static_cast<float>(step);
  in->timestamp = static_cast<float>(step) * Cfg::kFrameRate;
}

// Frames of the stream's steps: consecutive windows, one gap, capacity rows at two steps.
constexpr int kFrames[] = {5, 10, 15, 30, 35, 40};

template <class Cfg>
struct Engine {
  std::unique_ptr<SharpModel<Cfg>> model = std::make_unique<SharpModel<Cfg>>();
  std::unique_ptr<ModelInput<Cfg>> in = std::make_unique<ModelInput<Cfg>>();
  std::unique_ptr<ModelOutput<Cfg>> out = std::make_unique<ModelOutput<Cfg>>();
};

template <class Cfg>
int FrameStep(int i) {
  // nuScenes windows are 2 Hz frames: 1 apart with one 3-frame gap.
  return Cfg::kPreset == Preset::kNuscenes ? kFrames[i] / 5 : kFrames[i];
}

// `rerun` reads the single-file panel form (NAME.single.bin): the same bits.
template <class Cfg>
void CheckPreset(const char* blob_name) {
  const platform::AlignedFile* f = FixtureFile(blob_name);
  REQUIRE_FILE(f);
  const std::string single_name = std::string(blob_name, std::strlen(blob_name) - 4) + ".single.bin";
  const platform::AlignedFile* sf = FixtureFile(single_name.c_str());
  REQUIRE_FILE(sf);
  WeightBlob blob, single;
  ASSERT_STATUS(LoadWeightBlob(f->data(), f->size(), Cfg::kModel, &blob), Status::kOk);
  ASSERT_STATUS(LoadWeightBlob(sf->data(), sf->size(), Cfg::kModel, &single), Status::kOk);
  Engine<Cfg> serial, threaded, rerun;
  ASSERT_STATUS(serial.model->Init(blob), Status::kOk);
  ASSERT_STATUS(threaded.model->Init(blob), Status::kOk);
  ASSERT_STATUS(rerun.model->Init(single), Status::kOk);
  platform::WorkerPool pool;
  ASSERT_TRUE(pool.Init(2));
  TaskRunnerFor<platform::WorkerPool> runner(&pool);
  ASSERT_STATUS(threaded.model->SetTaskRunner(&runner), Status::kOk);
  auto saved = std::make_unique<typename SharpModel<Cfg>::State>();
  for (int i = 0; i < 6; ++i) {
    SCOPED_TRACE(i);
    const int step = FrameStep<Cfg>(i);
    const bool full = i == 1 || i == 4;
    MakeScene<Cfg>(step, full ? Cfg::kMaxAgents : 9, full ? Cfg::kMaxLanes : 30, serial.in.get());
    std::memcpy(static_cast<void*>(threaded.in.get()), serial.in.get(), sizeof(ModelInput<Cfg>));
    std::memcpy(static_cast<void*>(rerun.in.get()), serial.in.get(), sizeof(ModelInput<Cfg>));
    // A rejected step (timestamp not after the previous one) changes nothing.
    if (i > 0) {
      *saved = *serial.model->stream_state(0);
      const float t = serial.in->timestamp;
      serial.in->timestamp = static_cast<float>(FrameStep<Cfg>(i - 1)) * Cfg::kFrameRate;
      EXPECT_STATUS(serial.model->Step(0, *serial.in, serial.out.get()), Status::kStepTimestampNotIncreasing);
      EXPECT_EQ(std::memcmp(saved.get(), serial.model->stream_state(0), sizeof(*saved)), 0);
      serial.in->timestamp = t;
    }
    {
      testing::AllocationCounter counter;
      ASSERT_STATUS(serial.model->Step(0, *serial.in, serial.out.get()), Status::kOk);
      ASSERT_STATUS(threaded.model->Step(0, *threaded.in, threaded.out.get()), Status::kOk);
      EXPECT_EQ(counter.count(), 0u) << "heap allocation in Step";
    }
    ASSERT_STATUS(rerun.model->Step(0, *rerun.in, rerun.out.get()), Status::kOk);
    EXPECT_EQ(std::memcmp(serial.out.get(), threaded.out.get(), sizeof(ModelOutput<Cfg>)), 0) << "1 vs 2 workers";
    EXPECT_EQ(std::memcmp(serial.out.get(), rerun.out.get(), sizeof(ModelOutput<Cfg>)), 0) << "rerun, single file";
    // Outputs are finite, the probabilities a distribution over the preset's K modes.
    float sum = 0.0f;
    for (int k = 0; k < Cfg::kNumModes; ++k) sum += serial.out->probability[k];
    EXPECT_NEAR(sum, 1.0f, 1e-5f);
    EXPECT_TRUE(std::isfinite(serial.out->y_hat[Cfg::kNumModes - 1][Cfg::kFutureSteps - 1][0]));
  }
  EXPECT_TRUE(serial.model->stream_state(0)->has_previous);
}

TEST(PresetEngineTest, Av1StreamNoHeapDeterministic) { CheckPreset<Av1Default>("rt_av1_seed21.bin"); }
TEST(PresetEngineTest, NuscenesStreamNoHeapDeterministic) { CheckPreset<NuscenesDefault>("rt_nus_seed22.bin"); }
TEST(PresetEngineTest, CustomD64StreamNoHeapDeterministic) { CheckPreset<CustomSmallDefault>("rt_custom_seed23.bin"); }

}  // namespace
}  // namespace sharp
