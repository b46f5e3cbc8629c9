// Preprocessing of the Argoverse 1 preset: av1::SceneInput -> ModelInput<Cfg>.
//
// The official `Av1Dataset.process_single_agent` (src/datamodules/
// av1_dataset.py) with conf/datamodule/av1_stream.yaml (num_historical_steps
// 5, radius 150) for the window ending at the current frame, then the
// official `collate_fn` for a batch of one row, preceded by the float32
// conversion of `Av1Extractor` (av1_extractor.py); Cfg is an AV1
// configuration (T_h = 5, 10-point lanes). Used as preprocess.h:
//   av1::PrepareScene(scene, prepared);                         // once per step
//   av1::PreprocessTarget(prepared, id, scratch, input, info);  // per target
// What is computed and what is not bit-exact: the comment above
// PreprocessTarget below; the presets side by side: docs/presets_data.md.
// No heap, no exceptions. Statuses, in the order they are checked:
// docs/robustness.md section 7.5 (AV1 has no object type; kSceneDegenerateLane
// is for float32 points 4 and 5).
#pragma once

#include <cstdint>

#include "sharp/model/model_io.h"
#include "sharp/scene/preprocess.h"
#include "sharp/scene/preset_output_view.h"
#include "sharp/scene/scene_input_av1.h"
#include "sharp/status.h"

namespace sharp {
namespace scene {
namespace av1 {

// The scene in float32, as Av1Extractor stores it.
struct PreparedScene {
  bool ready = false;
  int num_tracks = 0;
  int num_lanes = 0;
  float timestamp = 0.0f;
  int64_t track_id[kMaxTracks] = {};
  bool valid[kMaxTracks][kHistoryFrames] = {};
  float xy[kMaxTracks][kHistoryFrames][2] = {};  // 0 where invalid
  float anchor_xy[kMaxTracks][2] = {};           // theta's start point
  bool head_valid[kMaxTracks] = {};              // both heading points observed
  float head_xy[kMaxTracks][2][2] = {};          // heading points (earlier, later)
  float lane_xy[kMaxLanes][kLanePoints][2] = {};
  float lane_id[kMaxLanes] = {};  // |x9 - y9|, world frame, float32
  bool dropped[kMaxTracks] = {};
  int num_dropped = 0;
  int64_t dropped_track_id[kMaxTracks] = {};
};

struct PreprocessScratch {
  uint32_t lane_valid_bits[kMaxLanes];
  float lane_dist[kMaxLanes];
  float lane_box[kMaxLanes][4];
  int16_t lane_list[kMaxLanes];
  int16_t agent_list[kMaxTracks];
  double agent_dist[kMaxTracks];  // float64 radius distance (the truncation key)
  float agent_xy[kMaxTracks][2];
};

// Validates the scene and converts it to float32. A track with a non-finite
// or implausible value in a valid window frame, heading frame or anchor is
// dropped (PreparedScene::dropped), not an error.
Status PrepareScene(const SceneInput& scene, PreparedScene& out);

namespace detail {
using OutputView = scene::detail::PresetOutputView<kHistoryFrames, kLanePoints>;
Status PreprocessTarget(const PreparedScene& scene, int64_t target_id, PreprocessScratch& scratch,
                        const OutputView& out);
}  // namespace detail

// Builds the model input of the track `target_id`.
//
// What PreprocessTarget computes (frames 0..4 of the window, 4 = current):
//   - origin = target position at frame 4 (float32, used as float64);
//     theta = atan2 in float64 of the float32 difference frame 4 - anchor
//     (scene_input_av1.h: the log's frame 0 in kOfficialReplay, the first
//     valid window frame in kCausal). cos/sin(theta) in float64 (the C
//     library's; torch uses SLEEF's float64 cos/sin, which differ by <= 1 ulp
//     of float64: no float32 result changed in the goldens).
//   - Rotation of a float32 point p in float64, rounded to float32:
//     x' = fma(dy, s, fma(dx, c, 0)), y' = fma(dy, c, fma(dx, -s, 0)) with
//     d = double(p) - origin (OpenBLAS dgemm's order; verified on torch 1.13).
//   - Agents: the target, then every other track valid at frame 4 whose
//     float64 distance sqrt(fma(dy, dy, dx * dx)) to the origin is < 150 m,
//     in input order; then the official outlier rule, as AV2 (preprocess.h):
//     an agent but the target is kept only if its rotated frame-4 position is
//     < 5 m from a point of the kept lanes (zeroed invalid points included),
//     evaluated in torch.cdist's float32 forms.
//   - Heading of each kept agent (every x_angles entry, as the official
//     `head.repeat(1, 20)`): (atan2(b' - a') + pi) mod 2pi - pi
//     in float32 of the rotated heading points a, b (kCausal: window frames 3
//     and 4; kOfficialReplay: the supplied frames 2k - 7, 2k - 6); 0 unless
//     both are valid.
//   - x_positions_diff: rotated differences where both frames are valid, else
//     0; frame 0 is 0. No speed feature (x_velocity_diff, where the model
//     input has it, is 0). x_type = 0 for every agent (the dataset's zero
//     x_attr). agent_ids = track id. x_centers = rotated frame-4 position.
//   - Lanes: 10 points rotated; valid inside the open box |x'|, |y'| < 150;
//     lanes without a valid point dropped; center = (p4 + p5) * 0.5 and
//     angle = atan2(p5 - p4) of the rotated points before zeroing (lpivot 5);
//     lane id = |x9 - y9| of the float32 world-frame point 9 (the last).
//   - timestamp = float32(time_s); padding as collate_fn (preprocess.h).
// Capacity: as preprocess.h (nearest kept, info.truncated).
//
// Not bit-exact on the reference platform (tests/data/av1_preprocess_golden):
// torch.atan2 uses SLEEF for whole blocks of 16 elements of the tensor and the
// C library's atan2f for the rest, this library SLEEF everywhere: the last
// n % 16 lane angles and agent headings can differ by 1 ulp (<= 4.8e-7 rad).
template <class Cfg>
Status PreprocessTarget(const PreparedScene& scene, int64_t target_id, PreprocessScratch& scratch,
                        ModelInput<Cfg>& input, PreprocessInfo<Cfg>& info) {
  return detail::PreprocessTarget(scene, target_id, scratch,
                                  scene::detail::MakePresetView<kHistoryFrames, kLanePoints>(input, info));
}

}  // namespace av1
}  // namespace scene
}  // namespace sharp
