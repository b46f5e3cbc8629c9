// World-frame scene input of one step of the nuScenes preset.
//
// What the official nuScenes pipeline (src/datamodules/nus_extractor.py,
// nus_dataset.py; conf/datamodule/nus_stream.yaml) reads for the window that
// ends at sample k - 1: 2 frames at 2 Hz of position and heading (the
// annotation's translation and quaternion yaw), the category, and 20-point
// centerlines in float64 (the extractor's interp_arc(20, ...) of the
// discretised lane; they stay float64 until the frame rotation). Capacities
// and plausibility limits are those of scene_input.h (docs/robustness.md
// section 1); the frame-to-frame displacement limit is kMaxSpeedMps * 0.5 s
// per frame. The look-ahead quirk of the heading and what QuirkMode does with
// it: Track::window_end_heading below, quirk_mode.h, docs/presets_data.md.
#pragma once

#include <cstdint>
#include <cstring>

#include "sharp/scene/quirk_mode.h"
#include "sharp/scene/scene_input.h"

namespace sharp {
namespace scene {
namespace nuscenes {

inline constexpr int kHistoryFrames = 2;  // T_h: 1 s at 2 Hz
inline constexpr int kLanePoints = 20;
inline constexpr double kFrameS = 0.5;
inline constexpr int kActorTypes = 7;  // rows of actor_type_embed; getCatId gives 0..5

struct TrackFrame {
  double x = 0.0;        // world frame, metres
  double y = 0.0;
  double heading = 0.0;  // radians (quaternion_yaw of the annotation)
  bool valid = false;    // annotated in this sample; the values are not read otherwise
};

struct HeadingSample {
  double heading = 0.0;
  bool valid = false;
};

struct Track {
  // Official agent id: the row in the extractor output (the target instance
  // 0, then the sample's other annotations in order). Unique in a SceneInput.
  int64_t id = 0;
  int32_t category = 5;  // CategoryId(category name): 0 .. kActorTypes - 1
  TrackFrame frames[kHistoryFrames];  // frames[1] is the current sample
  // Quirk P6 (quirk_mode.h, docs/presets_data.md): the model reads
  // x_angles[:, :, -1], and nus_dataset.py never splits the heading into
  // history and future, so that is the heading at the last frame of the
  // dataset window, sample min(k + 11, 16) of the 17-sample log: a future
  // frame. kCausal uses the heading of the current frame (frames[1]) instead;
  // kOfficialReplay uses `window_end_heading`, which the caller fills from the
  // log (not valid: the official code leaves the extractor's 0, unrotated).
  HeadingSample window_end_heading;   // kOfficialReplay only
};

struct LaneSegment {
  int64_t id = 0;  // the integrator's; the model's lane id is |x9 - y9| of point 9
  double centerline[kLanePoints][2] = {};
};

struct SceneInput {
  // Official nuScenes: time_s = (k - 1) * 0.5 for the window ending at sample k - 1.
  double time_s = 0.0;
  QuirkMode quirks = QuirkMode::kCausal;
  int num_tracks = 0;
  Track tracks[kMaxTracks];
  int num_lanes = 0;
  LaneSegment lanes[kMaxLanes];
  int num_targets = 0;
  int64_t target_ids[kMaxTargets] = {};

  // Back to the default state in place: no temporary of this size on the
  // stack, and no -Wclass-memaccess as a memset by the caller gives (the
  // struct has default member initializers). Every byte zero but the
  // tracks' default category.
  void Clear() {
    std::memset(static_cast<void*>(this), 0, sizeof *this);
    const Track d{};
    for (Track& t : tracks) t.category = d.category;
  }
};

// getCatId (nus_extractor.py) of a NUL-terminated nuScenes category name:
// the same substring tests in the same order. Never fails (unknown names: 5).
// The model's actor type: 0 car/ego, 1 human, 2 bicycle, 3 truck/bus.rigid/
// motorcycle/trailer/construction/other/unknown vehicle, 4 animal/object/
// static.manmade, 5 anything else.
int32_t CategoryId(const char* category_name);

}  // namespace nuscenes
}  // namespace scene
}  // namespace sharp
