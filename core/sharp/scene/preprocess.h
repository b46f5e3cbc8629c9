// Preprocessing (AV2): world-frame SceneInput -> ModelInput<Cfg> of one target.
//
// The official `Av2Dataset.process_single_agent` (src/datamodules/
// av2_dataset.py) for the window ending at the current frame, then the
// official `collate_fn` for a batch of one row, preceded by the float32
// conversion of `Av2Extractor` (av2_extractor.py). Within the model's
// capacity the result is the official one, bit for bit on the reference
// platform, masks, ids and counts included (what is computed, the capacity
// rule and the exceptions: the comment above PreprocessTarget below).
//
//   Status s = PrepareScene(scene, prepared);                  // once per step
//   s = PreprocessTarget(prepared, id, scratch, input, info);  // per target
//
// No heap, no exceptions. Statuses, in the order they are checked:
// docs/robustness.md section 7.5; on error the outputs are undefined.
#pragma once

#include <cstdint>

#include "sharp/model/model_io.h"
#include "sharp/scene/preset_output_view.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"

namespace sharp {
namespace scene {

// The scene in float32, as the official extractor stores it. Filled by
// PrepareScene; read-only for PreprocessTarget (several targets may be
// preprocessed from one PreparedScene concurrently, each with its own scratch).
struct PreparedScene {
  bool ready = false;
  int num_tracks = 0;
  int num_lanes = 0;
  float timestamp = 0.0f;
  int64_t track_id[kMaxTracks] = {};
  int32_t combined_type[kMaxTracks] = {};
  bool valid[kMaxTracks][kHistoryFrames] = {};
  float xy[kMaxTracks][kHistoryFrames][2] = {};   // 0 where invalid
  float heading[kMaxTracks][kHistoryFrames] = {};  // 0 where invalid
  float speed[kMaxTracks][kHistoryFrames] = {};    // |v| of the float32 velocity; 0 where invalid
  float lane_xy[kMaxLanes][kLanePoints][2] = {};
  float lane_id[kMaxLanes] = {};  // |x9 - y9|, world frame, float32
  // Tracks dropped for a non-finite or implausible value (scene_input.h):
  // every frame marked invalid here, so they are no agent of any target.
  bool dropped[kMaxTracks] = {};
  int num_dropped = 0;
  int64_t dropped_track_id[kMaxTracks] = {};  // their ids, in input order
};

// Per-target scratch (about 15 KiB); contents are meaningless between calls.
struct PreprocessScratch {
  uint32_t lane_valid_bits[kMaxLanes];
  float lane_dist[kMaxLanes];
  float lane_box[kMaxLanes][4];  // min x, min y, max x, max y of the 20 points (zeroed invalid ones included)
  int16_t lane_list[kMaxLanes];
  int16_t agent_list[kMaxTracks];
  float agent_dist[kMaxTracks];
  float agent_xy[kMaxTracks][2];  // rotated frame-9 position
};

template <class Cfg>
struct PreprocessInfo {
  bool truncated = false;        // agents_truncated || lanes_truncated
  bool agents_truncated = false;
  bool lanes_truncated = false;
  int official_num_agents = 0;   // agent tokens the official pipeline produces (target included)
  int official_num_lanes = 0;    // lane tokens the official pipeline produces
  int num_outliers = 0;          // agents that passed the radius rule but not the outlier rule (0 without it)
  // For each token row: index into SceneInput::tracks / SceneInput::lanes
  // (-1 for padding rows).
  int16_t agent_track_index[Cfg::kMaxAgents];
  int16_t lane_index[Cfg::kMaxLanes];
};

// Validates the scene and converts it to float32 (the extractor step).
// Statuses, in the order they are checked: docs/robustness.md section 7.5. A
// track with a bad value in a valid frame (NaN, Inf, beyond float32 or a
// plausibility limit of scene_input.h) is no error: it is dropped
// (PreparedScene::dropped).
Status PrepareScene(const SceneInput& scene, PreparedScene& out);

namespace detail {
using OutputView = PresetOutputView<kHistoryFrames, kLanePoints>;
Status PreprocessTarget(const PreparedScene& scene, int64_t target_id, PreprocessScratch& scratch,
                        const OutputView& out);
}  // namespace detail

// Builds the model input of the track `target_id`.
//
//   static SceneInput scene;            // filled by the integrator each step
//   static PreparedScene prepared;      // float32 scene (the extractor's output)
//   static PreprocessScratch scratch;   // per-target scratch, reused
//   static ModelInput<Av2Default> input;
//   static PreprocessInfo<Av2Default> info;
//   Status s = PrepareScene(scene, prepared);              // once per step
//   for (each target id)
//     s = PreprocessTarget(prepared, id, scratch, input, info);
//
// What PreprocessTarget computes (T_h = 10 frames, frame 9 = current):
//   - origin = target position at frame 9, theta = its heading (float32).
//     cos/sin(theta) are SLEEF's (torch_math.h), the rotation of a point p is
//     the row-vector product (p - origin) @ [[c, -s], [s, c]] as OpenBLAS's
//     sgemm evaluates it: x' = fma(dy, s, dx * c), y' = fma(dy, c, dx * -s).
//   - Agents: the target first, then every other track that is valid at frame
//     9 and whose float32 distance to the origin, sqrt(fma(dy, dy, dx * dx))
//     (torch.norm), is < 150 m (strict), in input order.
//   - Lanes: every input lane is rotated; a point is valid inside the open box
//     |x'| < 150, |y'| < 150; lanes without a valid point are dropped. Lane
//     center = (p9 + p10) * 0.5 and angle = atan2(p10 - p9) of the rotated
//     points before invalid points are set to 0; lane id = |x9 - y9| of the
//     world-frame float32 point 9.
//   - Outlier rule: every agent but the target whose frame-9 position is not
//     < 5 m from some point of the kept lanes (zeroed invalid points included)
//     is dropped and counted in `info.num_outliers`. Distances are evaluated
//     as torch.cdist does: with more than 25 agents or more than 25 lane
//     points through its matrix-product form
//     sqrt(max(0, ((-2x*u + -2y*v) + |a|^2) + |p|^2)) in sgemm's FMA order,
//     else directly as sqrt(fma(dy, dy, dx * dx)).
//   - Per kept agent and frame: rotated positions and (h - theta + pi) mod 2pi
//     - pi (Python's floor modulo, float32 constants) where valid; where a
//     frame is invalid the official code leaves the extractor's zeros, and so
//     does this. x_positions_diff / x_velocity_diff: difference to the previous
//     frame where both frames are valid, else 0; frame 0 is 0. Speeds are
//     sqrt(fma(vy, vy, vx * vx)) of the float32 velocity (extractor).
//   - x_centers = rotated frame-9 position; x_type = combined type; agent_ids
//     = track id; x_key_valid_mask / lane_key_valid_mask = any valid frame /
//     point (collate_fn); timestamp = float32(time_s); origin, theta.
//   - Rows past num_agents / num_lanes (up to the capacity) are padding as
//     collate_fn pads: zeros and false, agent id 0, lane id 0.2345f.
//
// Capacity: when more agents or lanes pass the official rules than the model
// holds (Cfg::kMaxAgents incl. the target, Cfg::kMaxLanes), the ones nearest
// the target are kept (agents: the float32 distance used for the radius;
// lanes: the smallest such distance over the lane's valid points; ties by
// input order), in input order, and `info.truncated` is set. This is not an
// error. The outlier rule is evaluated against all lanes that pass the box
// rule, before lanes are truncated, so the agents kept are always a subset of
// the official ones.
//
// Reference platform and what is not bit-exact: the goldens
// (tests/data/av2_preprocess_golden/README.md) come from the official code on
// PyTorch 1.13.1 (Debian), OpenBLAS 0.3.21, AVX2 kernels, x86-64. There:
//   - lane_angles: torch.atan2 on the tensor of all map lanes uses SLEEF for
//     whole blocks of 16 lanes and the C library's atan2f for the last
//     (num_lanes % 16) lanes; this library uses SLEEF for every lane, so those
//     tail lanes can differ by 1 ulp (<= 2.4e-7 rad). Everything else is
//     bit-exact, masks, ids and counts included.
//   - Another BLAS, or torch without vectorised kernels (CPU capability
//     DEFAULT), rounds the rotation and the cdist form differently (float
//     values within a few ulp; a 150 m box or 5 m decision can flip only for
//     a point within ~2e-5 m of the box edge, or an agent whose distance to
//     the nearest lane point is within 5 mm of 5 m).
//
// Statuses, in the order they are checked: docs/robustness.md section 7.5.
template <class Cfg>
Status PreprocessTarget(const PreparedScene& scene, int64_t target_id, PreprocessScratch& scratch,
                        ModelInput<Cfg>& input, PreprocessInfo<Cfg>& info) {
  // Every entry of x_angles is a window frame's heading (no repeated entries as AV1 / nuScenes).
  static_assert(Cfg::kAngleSteps == kHistoryFrames, "AV2 x_angles holds the T_h = 10 window headings");
  return detail::PreprocessTarget(scene, target_id, scratch,
                                  detail::MakePresetView<kHistoryFrames, kLanePoints>(input, info));
}

}  // namespace scene
}  // namespace sharp
