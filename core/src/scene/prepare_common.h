// PrepareScene of every dataset (preprocess.cpp, preprocess_av1.cpp,
// preprocess_nuscenes.cpp): the input counts and clock, dropped-track
// bookkeeping, unique ids, the lane checks and lane ids; PrepareSceneWith (at
// the end) chains them. What a dataset reads per track (types, headings,
// speeds, quirk fields) comes from its traits, kept in its own file.
// Templates over the dataset's SceneInput / PreparedScene, whose shared
// members have the same names.
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "preset_common.h"
#include "sharp/status.h"

namespace sharp {
namespace scene {
namespace preset {

// Capacities and time_s (scene_input.h); on success the scene's timestamp is
// set and no track is dropped yet.
template <class Input, class Prepared>
Status CheckSceneHeader(const Input& scene, Prepared& out) {
  out.ready = false;
  if (scene.num_tracks < 0 || scene.num_tracks > kMaxTracks) return Status::kSceneTooManyTracks;
  if (scene.num_lanes < 0 || scene.num_lanes > kMaxLanes) return Status::kSceneTooManyLanes;
  if (scene.num_targets < 0 || scene.num_targets > kMaxTargets) return Status::kSceneTooManyTargets;
  if (!ToFloat(scene.time_s, &out.timestamp)) return Status::kSceneNonFinite;
  if (!(std::fabs(scene.time_s) <= kMaxTimeS)) return Status::kSceneTimeOutOfRange;
  out.num_dropped = 0;
  return Status::kOk;
}

// Records whether track i is dropped (a non-finite or implausible value:
// !ok). A dropped track is no agent of any target: every frame invalid, its
// positions zero. Returns true where it was dropped, for the dataset to zero
// its own per-track values.
template <class Prepared>
bool DropTrackUnless(bool ok, int i, int64_t id, Prepared& out) {
  constexpr int T = static_cast<int>(std::extent<decltype(out.valid), 1>::value);
  out.dropped[i] = !ok;
  if (ok) return false;
  for (int t = 0; t < T; ++t) {
    out.valid[i][t] = false;
    out.xy[i][t][0] = out.xy[i][t][1] = 0.0f;
  }
  out.dropped_track_id[out.num_dropped++] = id;
  return true;
}

template <class Input>
bool HasDuplicateTrackId(const Input& scene) {
  for (int i = 0; i < scene.num_tracks; ++i) {
    for (int j = i + 1; j < scene.num_tracks; ++j) {
      if (scene.tracks[i].id == scene.tracks[j].id) return true;
    }
  }
  return false;
}

// The lanes as the extractor stores them: float32 (AV2, AV1) or float64
// (nuScenes), the element type of PreparedScene::lane_xy. A lane point must be
// finite (and within float32 where it is rounded) and in the world range; the
// angle's points kPivot and kPivot + 1 must not coincide (the official code
// would give the lane angle 0 silently); lane id = |x9 - y9| of point 9 in
// that precision, kept as float32. Then the scene is ready.
template <int kPivot, class Input, class Prepared>
Status PrepareLanes(const Input& scene, Prepared& out) {
  using Coord = std::remove_all_extents_t<decltype(out.lane_xy)>;
  constexpr int P = static_cast<int>(std::extent<decltype(out.lane_xy), 1>::value);
  static_assert(kPivot + 1 < P && 9 < P, "the angle's points and point 9 are on the centerline");
  for (int l = 0; l < scene.num_lanes; ++l) {
    const auto& lane = scene.lanes[l];
    Coord(*xy)[2] = out.lane_xy[l];
    for (int p = 0; p < P; ++p) {
      const double x = lane.centerline[p][0], y = lane.centerline[p][1];
      if constexpr (std::is_same_v<Coord, float>) {
        if (!ToFloat(x, &xy[p][0]) || !ToFloat(y, &xy[p][1])) return Status::kSceneNonFinite;
      } else {
        static_assert(std::is_same_v<Coord, double>, "lanes are float32 or float64");
        if (!std::isfinite(x) || !std::isfinite(y)) return Status::kSceneNonFinite;
        xy[p][0] = x;
        xy[p][1] = y;
      }
      if (!InWorld(x, y)) return Status::kSceneLaneOutOfRange;
    }
    if (xy[kPivot][0] == xy[kPivot + 1][0] && xy[kPivot][1] == xy[kPivot + 1][1]) return Status::kSceneDegenerateLane;
    out.lane_id[l] = static_cast<float>(std::fabs(xy[9][0] - xy[9][1]));  // torch.abs(l_pos[:, 9, 0] - l_pos[:, 9, 1])
    if (!std::isfinite(out.lane_id[l])) return Status::kSceneNonFinite;
  }
  if (scene.num_lanes == 0) return Status::kSceneNoLanes;
  out.num_tracks = scene.num_tracks;
  out.num_lanes = scene.num_lanes;
  out.ready = true;
  return Status::kOk;
}

// The whole scene step for dataset traits D, which give:
//   kLanePivot                  the lane angle's points (the degenerate-lane check)
//   ReadTrack(scene, i, out, &ok)   track i's values; ok = false: drop it;
//                               a status for an input error (a bad type)
//   ClearTrack(i, out)          zero the dataset's own values of a dropped track
template <class D, class Input, class Prepared>
Status PrepareSceneWith(const Input& scene, Prepared& out) {
  Status s = CheckSceneHeader(scene, out);
  if (s != Status::kOk) return s;
  for (int i = 0; i < scene.num_tracks; ++i) {
    bool ok = true;
    s = D::ReadTrack(scene, i, out, &ok);
    if (s != Status::kOk) return s;
    if (DropTrackUnless(ok, i, scene.tracks[i].id, out)) D::ClearTrack(i, out);
  }
  if (HasDuplicateTrackId(scene)) return Status::kSceneDuplicateTrackId;
  return PrepareLanes<D::kLanePivot>(scene, out);
}

}  // namespace preset
}  // namespace scene
}  // namespace sharp
