// The smallest complete C++ use of sharp-embedded: the world-frame engine in static memory steps a
// made-up road three times, 1 s apart, and prints each target's most likely trajectory.
#include <cstdio>  // std::printf, std::puts

#include "sharp/blob/blob_loader.h"     // sharp::WeightBlob, sharp::LoadWeightBlob
#include "sharp/engine/world_engine.h"  // sharp::engine::WorldEngine, WorldStepResult, WorldTargetResult
#include "sharp/engine_config.h"        // sharp::Av2WorldDefault
#include "sharp/scene/scene_input.h"    // sharp::scene::SceneInput, Track, ObjectType, kLanePoints
#include "sharp/status.h"               // sharp::Status, sharp::StatusName
#include "sharp_platform/file.h"        // sharp::platform::AlignedFile, ReadFileAligned (hosts only)

namespace scn = sharp::scene;
using Cfg = sharp::Av2WorldDefault;             // the AV2 network; 64 agents, 256 lanes, 16 target streams
static sharp::engine::WorldEngine<Cfg> engine;  // megabytes: static storage, never the stack
static sharp::engine::WorldStepResult<Cfg, 2> result;  // one row per target asked for
static scn::SceneInput scene;                          // refilled every step
static sharp::WeightBlob weights;                      // a checked view of the blob's bytes

// Two straight lanes along +x (y = 0 and 3.5 m, 4 segments of 50 m each), three cars on them (at
// x0 when t = 0, v m/s) seen at 10 Hz over the 1 s ending at time_s; tracks 1 and 2 are the targets.
static void MakeScene(double time_s) {
  const struct { int id; double x0, y, v; } cars[] = {{1, 0.0, 0.0, 10.0}, {2, 15.0, 3.5, 8.0}, {3, -20.0, 0.0, 12.0}};
  scene.Clear();
  scene.time_s = time_s;
  for (int l = 0; l < 8; ++l, ++scene.num_lanes)  // the model ignores agents > 5 m from every lane point
    for (int p = 0; p < scn::kLanePoints; ++p) {
      scene.lanes[l].centerline[p][0] = -50.0 + 50.0 * (l % 4) + 50.0 * p / (scn::kLanePoints - 1);
      scene.lanes[l].centerline[p][1] = l < 4 ? 0.0 : 3.5;
    }
  for (const auto& c : cars) {
    scn::Track& t = scene.tracks[scene.num_tracks++];
    t.id = c.id;
    t.type = scn::ObjectType::kVehicle;
    for (int k = 0; k < scn::kHistoryFrames; ++k)  // x, y, heading, vx, vy, valid; frame 9 is now
      t.frames[k] = {c.x0 + c.v * (time_s - 0.9 + 0.1 * k), c.y, 0.0, c.v, 0.0, true};
    if (t.id != 3) scene.target_ids[scene.num_targets++] = t.id;
  }
}

int main(int argc, char** argv) {
  static sharp::platform::AlignedFile blob;  // 64-byte aligned; an ECU links the blob into flash instead
  if (argc != 2 || !sharp::platform::ReadFileAligned(argv[1], &blob)) return std::puts("usage: minimal WEIGHTS.bin"), 2;
  sharp::Status s = sharp::LoadWeightBlob(blob.data(), blob.size(), Cfg::kModel, &weights);  // copies nothing
  if (s == sharp::Status::kOk) s = engine.Init(weights);  // no allocation from here on
  for (int step = 1; step <= 3 && s == sharp::Status::kOk; ++step) {
    MakeScene(step);
    s = engine.Step(scene, &result);  // each target's stream remembers its previous steps
    for (int i = 0; i < result.num_targets && s == sharp::Status::kOk; ++i) {
      const sharp::engine::WorldTargetResult<Cfg>& r = result.targets[i];
      if ((s = r.status) != sharp::Status::kOk) break;  // a kOk step can still hold a failed target
      int k = 0;  // the most likely of the K modes; its last point is 10 s ahead, world frame
      for (int j = 1; j < Cfg::kNumModes; ++j) k = r.probabilities[j] > r.probabilities[k] ? j : k;
      const double* end = r.trajectories[k][Cfg::kFutureSteps - 1];
      std::printf("t=%d s track %d: p=%.3f, in 10 s at (%.1f, %.1f)\n", step, static_cast<int>(r.track_id),
                  r.probabilities[k], end[0], end[1]);
    }
  }
  if (s != sharp::Status::kOk) return std::printf("failed: %s\n", sharp::StatusName(s)), 1;
  return std::puts("minimal: 3 steps, every target predicted"), 0;
}
