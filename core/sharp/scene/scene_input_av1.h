// World-frame scene input of one step of the Argoverse 1 preset.
//
// What the official AV1 pipeline (src/datamodules/av1_extractor.py,
// av1_dataset.py; conf/datamodule/av1_stream.yaml) reads for the window that
// ends at log frame k - 1: positions only (no heading, velocity or object
// type: the dataset sets every actor type to 0), 5 frames at 10 Hz, and
// 10-point Argoverse-1 centerlines. Capacities and plausibility limits are
// those of scene_input.h (docs/robustness.md section 1); the frame-to-frame
// displacement limit is kMaxSpeedMps * 0.1 s per frame. The caller's doubles
// are rounded to float32 where the official extractor does (.float() of the
// CSV values and centerlines); the frame rotation is then done in float64 as
// av1_dataset.py does it (preprocess_av1.h).
// The official look-ahead quirks and what QuirkMode does with them:
// Track::theta_anchor below, quirk_mode.h, docs/presets_data.md.
#pragma once

#include <cstdint>
#include <cstring>

#include "sharp/scene/quirk_mode.h"
#include "sharp/scene/scene_input.h"

namespace sharp {
namespace scene {
namespace av1 {

inline constexpr int kHistoryFrames = 5;  // T_h: 0.5 s at 10 Hz
inline constexpr int kLanePoints = 10;    // Argoverse-1 centerlines (no resampling)
inline constexpr double kFrameS = 0.1;

struct PointFrame {
  double x = 0.0;  // world frame, metres
  double y = 0.0;
  bool valid = false;  // observed; x, y are not read otherwise
};

struct Track {
  // The official agent id is the track's row in the extractor output (focal 0,
  // then the other tracks in order of first appearance in the CSV). Unique in
  // a SceneInput; keep it stable over time (the model matches ids across steps).
  int64_t id = 0;
  // frames[0] is the oldest frame of the window, frames[4] the current one.
  PointFrame frames[kHistoryFrames];
  // Quirks (quirk_mode.h, docs/presets_data.md). In QuirkMode::kCausal only
  // `frames` are read:
  //   theta   = direction from the target's first valid window frame to its
  //             last (official at k = 5: frame 0 of the log to frame 4);
  //   heading = direction from window frame 3 to frame 4 of each agent.
  // In QuirkMode::kOfficialReplay the official values are built from the
  // two fields below, which the caller fills from the log:
  //   theta_anchor  = the track's position at log frame 0 (P9: theta is the
  //                   direction from there to frame k - 1; the official code
  //                   uses the extractor's (0, 0) where frame 0 is unobserved,
  //                   and so does this when valid is false);
  //   heading_frames = its positions at log frames 2k - 7 and 2k - 6 (P10:
  //                   window indices k - 2 and k - 1 of the 50-frame slice that
  //                   starts at k - 5; the heading is 0 unless both are valid).
  PointFrame theta_anchor;
  PointFrame heading_frames[2];  // log frames 2k - 7, 2k - 6 (earlier first)
};

struct LaneSegment {
  int64_t id = 0;  // the integrator's; the model's lane id is |x9 - y9| of point 9
  // Argoverse-1 centerline (ArgoverseMap.get_lane_segment_centerline, x and y),
  // 10 points in the direction of travel; the official extractor skips shorter
  // ones, longer ones break its torch.stack.
  double centerline[kLanePoints][2] = {};
};

struct SceneInput {
  // Official AV1: time_s = k * 0.1 for the window ending at log frame k - 1.
  double time_s = 0.0;
  QuirkMode quirks = QuirkMode::kCausal;
  int num_tracks = 0;
  Track tracks[kMaxTracks];
  int num_lanes = 0;
  LaneSegment lanes[kMaxLanes];  // official: the extractor's lane order
  int num_targets = 0;
  int64_t target_ids[kMaxTargets] = {};

  // Back to the default state (every byte zero) in place: no temporary of
  // this size on the stack, and no -Wclass-memaccess as a memset by the
  // caller gives (the struct has default member initializers).
  void Clear() { std::memset(static_cast<void*>(this), 0, sizeof *this); }
};

}  // namespace av1
}  // namespace scene
}  // namespace sharp
