// sharp_replay for the AV1 and nuScenes presets (a blob whose preset is av1 or
// nus, a scenario file of version 2 with dataset av1 / nuscenes):
//
//   sharp_replay SCENARIO_FILE --weights BLOB [--quirks official|causal] [--golden FILE]
//
// One WorldEngine<Cfg> of the blob's preset (engine_config.h: Av1EngineConfig /
// NuscenesEngineConfig, 64 agents and 256 / 128 lanes, 8 slots) replays the
// windows ending at the official split points: AV1 k = 5, 10, 15, 20 (0.5 s
// apart; time_s = k * 0.1), nuScenes k = 2, 3, 4, 5 (every sample of the 2.5 s
// history; time_s = (k - 1) * 0.5; the official split points are 4 and 5),
// up to the scenario's num_history.
// Windows: scenario_file.h BuildWindowAv1 / BuildWindowNuscenes, in the
// QuirkMode --quirks names (default official: the official datasets'
// look-ahead values, read from the file; causal: only the window;
// docs/presets_data.md). Targets: the focal track, then the scored tracks,
// each one stream over the replay. Per step: the step status and per target
// its status and minADE/minFDE over the ground truth (as sharp_replay.cpp,
// k = 1 and the K modes). The last line is `hash: <16 hex>` over the same
// bytes as sharp_replay's (replay_common.h HashStep). No SVG or dump output.
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "common/replay_common.h"
#include "common/scenario_file.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/status.h"

namespace sharp::tools {
namespace {

template <class Cfg, class Build>
int Run(const ReplayOptions& opt, const Scenario& sc, const platform::AlignedFile& blob_file, int first_k,
        int stride, Build build) {
  using Engine = engine::WorldEngine<Cfg>;
  using Result = engine::WorldStepResult<Cfg>;
  static WeightBlob blob;
  static Engine engine;
  static typename Engine::SceneInput scene;
  static Result result;
  Status st = LoadWeightBlob(blob_file.data(), blob_file.size(), Cfg::kModel, &blob);
  if (st == Status::kOk) st = engine.Init(blob);
  if (st != Status::kOk) {
    std::fprintf(stderr, "sharp_replay: %s: %s\n", opt.weights.c_str(), StatusName(st));
    return 1;
  }
  const scene::QuirkMode mode =
      opt.causal_quirks ? scene::QuirkMode::kCausal : scene::QuirkMode::kOfficialReplay;
  const std::vector<TargetInfo> targets = ReplayTargets(sc);
  std::printf("preset %s: %d agents, %d lanes per target, K = %d, T_f = %d x %g s, quirks %s\n", Cfg::kModel.preset,
              Cfg::kMaxAgents, Cfg::kMaxLanes, Cfg::kNumModes, Cfg::kFutureSteps,
              static_cast<double>(Cfg::kFrameRate), opt.causal_quirks ? "causal" : "official");
  Hasher hs;
  int rc = 0;
  for (int k = first_k; k <= sc.num_history; k += stride) {
    std::string why;
    if (!build(sc, k, mode, &scene, &why)) {
      std::fprintf(stderr, "sharp_replay: %s: %s\n", opt.scenario.c_str(), why.c_str());
      return 1;
    }
    for (const TargetInfo& t : targets) {
      if (sc.tracks[static_cast<size_t>(t.track_index)].At(k - 1) != nullptr) scene.target_ids[scene.num_targets++] = t.id;
    }
    st = engine.Step(scene, &result);
    std::printf("step k=%d (time %.1f s, %d tracks, %d lanes): %s, %d targets\n", k, scene.time_s, scene.num_tracks,
                scene.num_lanes, StatusName(st), result.num_targets);
    HashStep(result, &hs);
    if (st != Status::kOk) {
      rc = 1;
      continue;
    }
    for (int i = 0; i < result.num_targets; ++i) {
      const auto& r = result.targets[i];
      const int ti = sc.FindTrackByIntId(r.track_id);
      std::printf("  %-6" PRId64 " %-22s", r.track_id, StatusName(r.status));
      if (r.status != Status::kOk) {
        std::printf("\n");
        continue;
      }
      const TargetMetrics m = ComputeTargetMetrics(r, GroundTruth(sc.tracks[static_cast<size_t>(ti)], k, Cfg::kFutureSteps));
      std::printf(" slot %d %s%s | H %3d | minADE1 %7.3f minFDE1 %7.3f minADE%d %7.3f minFDE%d %7.3f\n", r.slot,
                  r.new_stream ? "new " : "cont", r.truncated ? " truncated" : "", m.horizon, m.ade1, m.fde1,
                  Cfg::kNumModes, m.ade6, Cfg::kNumModes, m.fde6);
    }
  }
  return FinishReplay(opt, hs.h, rc);
}

}  // namespace

int ReplayPreset(const ReplayOptions& opt, const Scenario& sc, const platform::AlignedFile& blob_file,
                 const std::string& preset, bool biased) {
  if (preset == "av1" && sc.dataset == ScenarioDataset::kAv1) {
    return biased ? Run<Av1EngineConfig<64, 256, true, kReplaySlots>>(opt, sc, blob_file, 5, 5, BuildWindowAv1)
                  : Run<Av1EngineConfig<64, 256, false, kReplaySlots>>(opt, sc, blob_file, 5, 5, BuildWindowAv1);
  }
  if (preset == "nus" && sc.dataset == ScenarioDataset::kNuscenes) {
    return biased
               ? Run<NuscenesEngineConfig<64, 128, true, kReplaySlots>>(opt, sc, blob_file, 2, 1, BuildWindowNuscenes)
               : Run<NuscenesEngineConfig<64, 128, false, kReplaySlots>>(opt, sc, blob_file, 2, 1,
                                                                         BuildWindowNuscenes);
  }
  std::fprintf(stderr, "sharp_replay: a '%s' blob cannot replay a %s scenario\n", preset.c_str(),
               sc.dataset == ScenarioDataset::kAv1 ? "av1" : sc.dataset == ScenarioDataset::kNuscenes ? "nuscenes"
                                                                                                       : "av2");
  return 1;
}

}  // namespace sharp::tools
