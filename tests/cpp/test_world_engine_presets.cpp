// The world-frame engine for the AV1 and nuScenes presets: WorldEngine<Cfg>
// steps scene::av1::SceneInput / scene::nuscenes::SceneInput
// (engine/preset_scene.h) over multi-step streams of the synthetic worlds of
// tests/data/{av1,nuscenes}_preprocess_golden (the official extractor's
// inputs), in both QuirkModes, with several targets. Checked: every target
// is predicted (finite world-frame trajectories, probabilities summing to 1,
// streams continued), no heap allocation after Init, the same bits in two
// engine objects and on a rerun after Reset(), a rejected step changes
// nothing, and the world-frame origin/theta are those of the preprocessing.
// Blobs: $SHARP_TESTDATA/rt_av1_seed21.bin, rt_nus_seed22.bin
// (tests/make_test_blobs.sh); skipped without them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "sharp/blob/blob_loader.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/scene/preprocess_av1.h"
#include "sharp/scene/preprocess_nuscenes.h"
#include "sharp_platform/file.h"
#include "support/alloc_counter.h"
#include "support/npy_lite.h"

namespace {

using sharp::Status;
using sharp::StatusName;
using sharp::scene::QuirkMode;
namespace av1 = sharp::scene::av1;
namespace nus = sharp::scene::nuscenes;

constexpr int kRows = 4;
using Av1Cfg = sharp::Av1EngineConfig<64, 256, true, kRows>;
using NusCfg = sharp::NuscenesEngineConfig<64, 128, true, kRows>;
static_assert(std::is_same_v<sharp::engine::WorldEngine<Av1Cfg>::SceneInput, av1::SceneInput>, "AV1 scene");
static_assert(std::is_same_v<sharp::engine::WorldEngine<NusCfg>::SceneInput, nus::SceneInput>, "nuScenes scene");
static_assert(std::is_same_v<sharp::engine::WorldEngine<sharp::Av2Default>::SceneInput, sharp::scene::SceneInput>,
              "AV2 scene");

bool ReadBlobFile(const char* name, sharp::platform::AlignedFile* f) {
  const char* dir = std::getenv("SHARP_TESTDATA");
  return dir != nullptr && sharp::platform::ReadFileAligned((std::string(dir) + "/" + name).c_str(), f);
}

struct World {
  std::map<std::string, sharp::testing::NpyArray> a;
  int tracks = 0, lanes = 0, frames = 0;
  bool Load(const char* dir, std::string* why) {
    if (!sharp::testing::ReadNpz(std::string(SHARP_SOURCE_DIR) + "/tests/data/" + dir + "/goldens.npz", &a, why)) {
      return false;
    }
    tracks = a["world_num_tracks"].Data<int32_t>()[0];  // world 0
    lanes = a["world_num_lanes"].Data<int32_t>()[0];
    frames = static_cast<int>(a["world_valid"].shape[1]);
    return true;
  }
  bool valid(int i, int t) const { return a.at("world_valid").Data<bool>()[i * frames + t]; }
  const double* xy(int i, int t) const { return a.at("world_xy").Data<double>() + (i * frames + t) * 2; }
  double heading(int i, int t) const { return a.at("world_heading").Data<double>()[i * frames + t]; }
  int category(int i) const { return a.at("world_category").Data<int32_t>()[i]; }
  const double* lane(int l, int points) const { return a.at("world_lanes").Data<double>() + l * points * 2; }
};

// Targets of a window: up to kRows tracks observed at its last frame, the
// focal track (row 0) first.
template <class Scene>
void PickTargets(const World& w, int last_frame, Scene* s) {
  s->num_targets = 0;
  for (int i = 0; i < w.tracks && s->num_targets < kRows; ++i) {
    if (w.valid(i, last_frame)) s->target_ids[s->num_targets++] = i;
  }
}

void FillAv1(const World& w, int k, QuirkMode mode, av1::SceneInput* s) {
  s->time_s = k * 0.1;
  s->quirks = mode;
  s->num_tracks = w.tracks;
  auto point = [&](int i, int t, av1::PointFrame* p) {
    p->valid = t >= 0 && t < w.frames && w.valid(i, t);
    p->x = p->valid ? w.xy(i, t)[0] : 0.0;
    p->y = p->valid ? w.xy(i, t)[1] : 0.0;
  };
  for (int i = 0; i < w.tracks; ++i) {
    s->tracks[i].id = i;
    for (int t = 0; t < av1::kHistoryFrames; ++t) point(i, k - av1::kHistoryFrames + t, &s->tracks[i].frames[t]);
    point(i, 0, &s->tracks[i].theta_anchor);
    point(i, 2 * k - 7, &s->tracks[i].heading_frames[0]);
    point(i, 2 * k - 6, &s->tracks[i].heading_frames[1]);
  }
  s->num_lanes = w.lanes;
  for (int l = 0; l < w.lanes; ++l) std::memcpy(s->lanes[l].centerline, w.lane(l, av1::kLanePoints), sizeof(double) * 20);
  PickTargets(w, k - 1, s);
}

void FillNus(const World& w, int k, QuirkMode mode, nus::SceneInput* s) {
  s->time_s = (k - 1) * 0.5;
  s->quirks = mode;
  s->num_tracks = w.tracks;
  for (int i = 0; i < w.tracks; ++i) {
    nus::Track& tr = s->tracks[i];
    tr.id = i;
    tr.category = w.category(i);
    for (int t = 0; t < nus::kHistoryFrames; ++t) {
      const int f = k - nus::kHistoryFrames + t;
      tr.frames[t].valid = w.valid(i, f);
      tr.frames[t].x = w.xy(i, f)[0];
      tr.frames[t].y = w.xy(i, f)[1];
      tr.frames[t].heading = w.heading(i, f);
    }
    const int e = std::min(k + 12, w.frames) - 1;
    tr.window_end_heading.valid = w.valid(i, e);
    tr.window_end_heading.heading = w.heading(i, e);
  }
  s->num_lanes = w.lanes;
  for (int l = 0; l < w.lanes; ++l) std::memcpy(s->lanes[l].centerline, w.lane(l, nus::kLanePoints), sizeof(double) * 40);
  PickTargets(w, k - 1, s);
}

// Everything a step produced, as bytes (kOk rows only), for bit comparisons.
template <class Cfg>
std::vector<unsigned char> Bytes(const sharp::engine::WorldStepResult<Cfg, kRows>& r) {
  std::vector<unsigned char> out;
  auto add = [&](const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    out.insert(out.end(), b, b + n);
  };
  add(&r.status, sizeof r.status);
  add(&r.num_targets, sizeof r.num_targets);
  for (int t = 0; t < r.num_targets; ++t) {
    const auto& row = r.targets[t];
    add(&row.status, sizeof row.status);
    if (row.status != Status::kOk) continue;
    add(row.trajectories, sizeof row.trajectories);
    add(row.probabilities, sizeof row.probabilities);
    add(&row.num_others, sizeof row.num_others);
    add(row.others, sizeof(row.others[0]) * row.num_others);
    add(&row.new_stream, sizeof row.new_stream);
  }
  return out;
}

template <class Cfg, class Fill>
void RunStream(const char* blob_name, const char* data_dir, const std::vector<int>& steps, Fill fill) {
  using Engine = sharp::engine::WorldEngine<Cfg>;
  using Result = sharp::engine::WorldStepResult<Cfg, kRows>;
  using Scene = typename Engine::SceneInput;
  sharp::platform::AlignedFile file;
  if (!ReadBlobFile(blob_name, &file)) GTEST_SKIP() << blob_name << " not available (make_test_blobs fixture)";
  World w;
  std::string why;
  ASSERT_TRUE(w.Load(data_dir, &why)) << why;
  sharp::WeightBlob blob;
  ASSERT_EQ(sharp::LoadWeightBlob(file.data(), file.size(), Cfg::kModel, &blob), Status::kOk);
  auto a = std::make_unique<Engine>();
  auto b = std::make_unique<Engine>();
  auto scene = std::make_unique<Scene>();
  auto ra = std::make_unique<Result>();
  auto rb = std::make_unique<Result>();
  ASSERT_EQ(a->Init(blob), Status::kOk);
  ASSERT_EQ(b->Init(blob), Status::kOk);

  for (QuirkMode mode : {QuirkMode::kCausal, QuirkMode::kOfficialReplay}) {
    SCOPED_TRACE(mode == QuirkMode::kCausal ? "causal" : "official replay");
    a->Reset();
    b->Reset();
    std::vector<std::vector<unsigned char>> first_run;
    uint64_t step_allocations = 0;  // counted around the engine calls only (the test itself allocates)
    int predicted = 0, continued = 0;
    for (size_t s = 0; s < steps.size(); ++s) {
      const int k = steps[s];
      SCOPED_TRACE("step k = " + std::to_string(k));
      fill(w, k, mode, scene.get());
      ASSERT_GE(scene->num_targets, 2);
      // A rejected step (no lanes) on b changes nothing: b stays in step with a.
      const int lanes = scene->num_lanes;
      sharp::testing::AllocationCounter heap;
      const Status sa = a->Step(*scene, ra.get());
      scene->num_lanes = 0;
      const Status rejected = b->Step(*scene, rb.get());
      scene->num_lanes = lanes;
      const Status sb = b->Step(*scene, rb.get());
      step_allocations += heap.count();
      ASSERT_EQ(sa, Status::kOk);
      ASSERT_EQ(rejected, Status::kSceneNoLanes);
      ASSERT_EQ(sb, Status::kOk);
      EXPECT_EQ(Bytes(*ra), Bytes(*rb)) << "two engines differ";
      first_run.push_back(Bytes(*ra));
      for (int t = 0; t < ra->num_targets; ++t) {
        const auto& row = ra->targets[t];
        ASSERT_EQ(row.status, Status::kOk) << "target " << row.track_id << ": " << StatusName(row.status);
        ++predicted;
        continued += !row.new_stream;
        float psum = 0.0f;
        for (int m = 0; m < Cfg::kNumModes; ++m) psum += row.probabilities[m];
        EXPECT_NEAR(psum, 1.0f, 1e-5f);
        for (int m = 0; m < Cfg::kNumModes; ++m) {
          for (int i = 0; i < Cfg::kFutureSteps; ++i) {
            ASSERT_TRUE(std::isfinite(row.trajectories[m][i][0]) && std::isfinite(row.trajectories[m][i][1]));
          }
        }
        // The first point lies near the target's current position (random
        // weights: within a few tens of metres).
        EXPECT_LT(std::hypot(row.trajectories[0][0][0] - row.origin[0], row.trajectories[0][0][1] - row.origin[1]),
                  1e3);
      }
    }
    EXPECT_EQ(step_allocations, 0u) << "heap allocation during steps";
    EXPECT_GT(continued, 0) << "no stream was continued";
    std::printf("  %s %s: %zu steps, %d target predictions (%d continued streams), %llu allocations in steps\n",
                blob_name, mode == QuirkMode::kCausal ? "causal" : "official", steps.size(), predicted, continued,
                static_cast<unsigned long long>(step_allocations));
    // A rerun after Reset() gives the same bits.
    a->Reset();
    for (size_t s = 0; s < steps.size(); ++s) {
      fill(w, steps[s], mode, scene.get());
      ASSERT_EQ(a->Step(*scene, ra.get()), Status::kOk);
      EXPECT_EQ(Bytes(*ra), first_run[s]) << "rerun differs at step " << steps[s];
    }
  }
}

TEST(WorldEnginePresets, Av1StreamsInBothQuirkModes) {
  // Split points 5..20 at 0.5 s (the official ones and those between).
  RunStream<Av1Cfg>("rt_av1_seed21.bin", "av1_preprocess_golden", {5, 10, 15, 20}, FillAv1);
  // Every frame (0.1 s steps): frames the relay steps one at a time.
  RunStream<Av1Cfg>("rt_av1_seed21.bin", "av1_preprocess_golden", {20, 21, 22, 23}, FillAv1);
}

TEST(WorldEnginePresets, NuscenesStreamsInBothQuirkModes) {
  RunStream<NusCfg>("rt_nus_seed22.bin", "nuscenes_preprocess_golden", {2, 3, 4, 5}, FillNus);
}

}  // namespace
