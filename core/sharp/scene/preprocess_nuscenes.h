// Preprocessing of the nuScenes preset: nuscenes::SceneInput -> ModelInput<Cfg>.
//
// The official `NusDataset.process_single_agent` (src/datamodules/
// nus_dataset.py) with conf/datamodule/nus_stream.yaml (num_historical_steps
// 2, radius 100) for the window ending at the current sample, then the
// official `collate_fn` for a batch of one row, preceded by the float32
// conversion of the extractor's processAgentData (nus_extractor.py). Used as
// preprocess.h, with Cfg a nuScenes configuration (T_h = 2, 20-point lanes).
// What is computed and what is not bit-exact: the comment above
// PreprocessTarget below; the presets side by side: docs/presets_data.md.
// No heap, no exceptions. Statuses, in the order they are checked:
// docs/robustness.md section 7.5 (kSceneBadObjectType for a category outside
// 0 .. kActorTypes - 1; kSceneDegenerateLane for float64 points 4 and 5).
#pragma once

#include <cstdint>

#include "sharp/model/model_io.h"
#include "sharp/scene/preprocess.h"
#include "sharp/scene/preset_output_view.h"
#include "sharp/scene/scene_input_nuscenes.h"
#include "sharp/status.h"

namespace sharp {
namespace scene {
namespace nuscenes {

struct PreparedScene {
  bool ready = false;
  int num_tracks = 0;
  int num_lanes = 0;
  float timestamp = 0.0f;
  int64_t track_id[kMaxTracks] = {};
  int32_t category[kMaxTracks] = {};
  bool valid[kMaxTracks][kHistoryFrames] = {};
  float xy[kMaxTracks][kHistoryFrames][2] = {};  // 0 where invalid
  float heading[kMaxTracks][kHistoryFrames] = {};
  bool end_valid[kMaxTracks] = {};  // the heading the model reads (entry T_h - 1)
  float end_heading[kMaxTracks] = {};
  double lane_xy[kMaxLanes][kLanePoints][2] = {};  // float64, as the extractor keeps them
  float lane_id[kMaxLanes] = {};
  bool dropped[kMaxTracks] = {};
  int num_dropped = 0;
  int64_t dropped_track_id[kMaxTracks] = {};
};

struct PreprocessScratch {
  uint32_t lane_valid_bits[kMaxLanes];
  float lane_dist[kMaxLanes];
  int16_t lane_list[kMaxLanes];
  int16_t agent_list[kMaxTracks];
  double agent_dist[kMaxTracks];  // float64 radius distance (the truncation key)
};

Status PrepareScene(const SceneInput& scene, PreparedScene& out);

namespace detail {
using OutputView = scene::detail::PresetOutputView<kHistoryFrames, kLanePoints>;
Status PreprocessTarget(const PreparedScene& scene, int64_t target_id, PreprocessScratch& scratch,
                        const OutputView& out);
}  // namespace detail

// Builds the model input of the track `target_id`.
//
// What PreprocessTarget computes (frames 0, 1 of the window, 1 = current):
//   - origin = target position at frame 1 (float32, used as float64), theta =
//     its float32 heading (used as float64); cos/sin in float64 (the C
//     library's; torch's SLEEF float64 cos/sin differ by <= 1 ulp of float64).
//   - Rotation in float64, rounded to float32, as preprocess_av1.h; for lanes
//     the float64 centerline points are rotated (no float32 step before).
//   - Agents: the target, then every other track valid at frame 1 whose
//     float64 distance to the origin is < 100 m, in input order. No outlier
//     rule (the official nuScenes dataset has none).
//   - x_angles: (h - float32(theta) + pi) mod 2pi - pi in float32 where the
//     frame is valid, else 0. Entries 0, 1 are the window's frames; the last
//     entry (the official x_angles[..., -1], the one the model reads) is
//     kCausal the current frame's, kOfficialReplay the supplied window-end
//     heading (quirk P6 of docs/presets_data.md; 0, unrotated, where it is
//     not valid); entries in between (the official window's other future
//     frames, never read) repeat the last. With a 2-entry x_angles, entry 1
//     is the one the model reads.
//   - x_positions_diff as preprocess_av1.h; no speed feature; x_type =
//     Track::category; agent_ids = track id; x_centers = rotated frame 1.
//   - Lanes: valid inside the open box |x'|, |y'| < 100; center = (p4 + p5) *
//     0.5, angle = atan2(p5 - p4) (nus_dataset.py L79-83); lane id =
//     float32(|x9 - y9|) of the float64 world point 9. The official lane ids
//     are float64; the model only compares ids for equality across steps, and
//     two lanes whose float64 ids differ but round to the same float32 would
//     be taken for the same lane by this library (not seen in the goldens).
//   - timestamp = float32(time_s); padding as collate_fn.
// Capacity: as preprocess.h (nearest kept, info.truncated).
// Not bit-exact: the atan2 tail of lane angles (preprocess_av1.h).
template <class Cfg>
Status PreprocessTarget(const PreparedScene& scene, int64_t target_id, PreprocessScratch& scratch,
                        ModelInput<Cfg>& input, PreprocessInfo<Cfg>& info) {
  return detail::PreprocessTarget(scene, target_id, scratch,
                                  scene::detail::MakePresetView<kHistoryFrames, kLanePoints>(input, info));
}

}  // namespace nuscenes
}  // namespace scene
}  // namespace sharp
