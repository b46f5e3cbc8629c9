// The world-frame scene of an engine configuration's dataset: its SceneInput,
// the float32 scene PrepareScene fills, the per-target scratch, the two
// preprocessing calls and the frame length. WorldEngine<Cfg> steps whatever
// scene its configuration's data layout names, so one engine template serves
// every preset (a preset is a type: scene/scene_input*.h, preprocess*.h).
//
// Chosen by the data sizes of the configuration (T_h, centerline points), so a
// custom network over an official dataset (CustomModel) gets that dataset's
// scene; the frame length must match too:
//   T_h 10, 20 points, 0.1 s: AV2      (scene/scene_input.h, preprocess.h)
//   T_h  5, 10 points, 0.1 s: AV1      (scene/scene_input_av1.h, preprocess_av1.h)
//   T_h  2, 20 points, 0.5 s: nuScenes (scene/scene_input_nuscenes.h, preprocess_nuscenes.h)
// Any other data layout has no world-frame preprocessing (the model-level
// SharpModel::Step still runs it); using it with WorldEngine does not compile.
#pragma once

#include <cstdint>

#include "sharp/model/model_io.h"
#include "sharp/scene/preprocess.h"
#include "sharp/scene/preprocess_av1.h"
#include "sharp/scene/preprocess_nuscenes.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"

namespace sharp::engine {
namespace detail {

struct Av2Scene {
  using Input = scene::SceneInput;
  using Prepared = scene::PreparedScene;
  using Scratch = scene::PreprocessScratch;
  static constexpr double kFrameS = scene::kFrameS;
  static Status Prepare(const Input& in, Prepared& out) { return scene::PrepareScene(in, out); }
  template <class Cfg>
  static Status Preprocess(const Prepared& p, int64_t id, Scratch& s, ModelInput<Cfg>& in,
                           scene::PreprocessInfo<Cfg>& info) {
    return scene::PreprocessTarget(p, id, s, in, info);
  }
};

struct Av1Scene {
  using Input = scene::av1::SceneInput;
  using Prepared = scene::av1::PreparedScene;
  using Scratch = scene::av1::PreprocessScratch;
  static constexpr double kFrameS = scene::av1::kFrameS;
  static Status Prepare(const Input& in, Prepared& out) { return scene::av1::PrepareScene(in, out); }
  template <class Cfg>
  static Status Preprocess(const Prepared& p, int64_t id, Scratch& s, ModelInput<Cfg>& in,
                           scene::PreprocessInfo<Cfg>& info) {
    return scene::av1::PreprocessTarget(p, id, s, in, info);
  }
};

struct NuscenesScene {
  using Input = scene::nuscenes::SceneInput;
  using Prepared = scene::nuscenes::PreparedScene;
  using Scratch = scene::nuscenes::PreprocessScratch;
  static constexpr double kFrameS = scene::nuscenes::kFrameS;
  static Status Prepare(const Input& in, Prepared& out) { return scene::nuscenes::PrepareScene(in, out); }
  template <class Cfg>
  static Status Preprocess(const Prepared& p, int64_t id, Scratch& s, ModelInput<Cfg>& in,
                           scene::PreprocessInfo<Cfg>& info) {
    return scene::nuscenes::PreprocessTarget(p, id, s, in, info);
  }
};

template <int HistorySteps, int LanePoints>
struct SceneOfLayout {
  static constexpr bool kKnown = false;
};
template <>
struct SceneOfLayout<scene::kHistoryFrames, scene::kLanePoints> : Av2Scene {
  static constexpr bool kKnown = true;
};
template <>
struct SceneOfLayout<scene::av1::kHistoryFrames, scene::av1::kLanePoints> : Av1Scene {
  static constexpr bool kKnown = true;
};
template <>
struct SceneOfLayout<scene::nuscenes::kHistoryFrames, scene::nuscenes::kLanePoints> : NuscenesScene {
  static constexpr bool kKnown = true;
};

}  // namespace detail

template <class Cfg>
struct PresetScene : detail::SceneOfLayout<Cfg::kHistorySteps, Cfg::kLanePoints> {
  static_assert(detail::SceneOfLayout<Cfg::kHistorySteps, Cfg::kLanePoints>::kKnown,
                "no world-frame scene for this data layout: T_h / centerline points must be an official "
                "dataset's (AV2 10/20, AV1 5/10, nuScenes 2/20)");
  static_assert(static_cast<float>(PresetScene::kFrameS) == Cfg::kFrameRate,
                "the configuration's frame length differs from its dataset's (AV2/AV1 0.1 s, nuScenes 0.5 s)");
};

}  // namespace sharp::engine
