// World-frame scene input of one prediction step: what the integrator fills.
//
// One SceneInput holds the current observation window of every tracked object
// and the map lane segments near the ego vehicle, all in one world (map) frame,
// plus the list of tracks to predict. It is a plain struct of fixed capacity:
// the integrator keeps one in static storage and overwrites it every step; no
// call allocates. Values are double, rounded to float32 by PrepareScene where
// the official pipeline rounds (below); the plausibility limits a value must
// meet are below too (docs/robustness.md: what happens beyond them).
#pragma once

#include <cstdint>
#include <cstring>

namespace sharp {
namespace scene {

inline constexpr int kHistoryFrames = 10;  // T_h: frames of one window (1 s at 10 Hz)
inline constexpr int kLanePoints = 20;     // centerline points of one lane segment
// Capacities (input side, independent of the model's token capacities in
// engine_config.h):
//   kMaxTracks  = 128  tracked objects per window. The test scenario has 20-29
//                      tracks with a state in any 1 s window (58 over its 11 s);
//                      128 is over 4x that. The model keeps at most Cfg::kMaxAgents of
//                      them per target (nearest first, see preprocess.h).
//   kMaxLanes   = 512  lane segments near the ego. The test scenario's local map
//                      has 71 (a ~100 m x 200 m area); 512 leaves room for a
//                      dense 300 m x 300 m box, the area the 150 m rule can reach.
//                      Only those inside a target's box become tokens
//                      (Cfg::kMaxLanes at most).
//   kMaxTargets = 64   tracks to predict in one step.
// Memory: sizeof(SceneInput) is about 227 KiB (doubles, as the caller has them);
// PrepareScene's float32 copy (PreparedScene) 105 KiB, the per-target scratch 16 KiB.
//
// Precision: the caller's values are double. The official pipeline converts the
// raw AV2 values (float64 in the parquet / map) to float32 before any arithmetic
// (av2_extractor.py: positions, headings and velocities with .float(), the
// centerlines after av2's float64 compute_midpoint_line). PrepareScene()
// (preprocess.h) rounds every value to float32 at that same point (round to
// nearest even, as torch's .float()), and computes the speed from the two
// rounded velocity components, as the extractor does. Doubles in the input
// therefore give bit-identical results to the official pipeline fed from the
// same float64 source; floats widened to double give what the official
// pipeline gives for those floats.
inline constexpr int kMaxTracks = 128;
inline constexpr int kMaxLanes = 512;
inline constexpr int kMaxTargets = 64;
inline constexpr double kFrameS = 0.1;   // frame length: 10 Hz

// Plausibility limits: what PrepareScene accepts as a real
// observation. Inside them the model's inputs stay small (agents within
// 150 m, lanes within the 150 m box, diffs of at most 10 m per frame), so
// the network cannot overflow; beyond them a value is a fault, not a scene.
//   * time_s: |time_s| <= kMaxTimeS = 2^17 s (36.4 h), else the step is
//     refused (kSceneTimeOutOfRange). There float32 still resolves 1/128 s,
//     under a tenth of a frame; above 2^20 s it no longer resolves a frame
//     (0.1 s) and the relay index would jump. Keep the stream clock small.
//   * world coordinates: |x|, |y| <= kMaxWorldCoordinateM = 1e6 m for every
//     valid track frame and every lane point (a lane beyond: the step is
//     refused, kSceneLaneOutOfRange; the map is static, a bad lane is a map
//     defect). float32 resolves 6 cm at 1e6 m: for accuracy keep the world
//     frame within ~1e4 m of its origin (AV2 city frames are).
//   * speed: |(vx, vy)| <= kMaxSpeedMps = 100 m/s in every valid frame, and
//     the displacement between two consecutive valid frames t' < t at most
//     kMaxSpeedMps * 0.1 s * (t - t') (10 m per frame).
//   * heading: any finite value (wrapped); a target's current heading must
//     be |theta| < 125 rad (kSceneHeadingOutOfRange, preprocess.h).
// A track that breaks a limit, or holds NaN/Inf (or a value beyond float32)
// in a valid frame, is DROPPED from the step: it is no agent of any target,
// and PreparedScene / the engines' results name it (dropped track ids). The
// other targets are predicted; a dropped target gets kSceneBadTrack in its
// own row. Values of invalid frames are never read.
inline constexpr double kMaxTimeS = 131072.0;
inline constexpr double kMaxWorldCoordinateM = 1.0e6;
inline constexpr double kMaxSpeedMps = 100.0;

// AV2 object types (av2 ObjectType; the numbering of OBJECT_TYPE_MAP in the
// official av2_data_utils.py).
enum class ObjectType : uint8_t {
  kVehicle = 0,
  kPedestrian = 1,
  kMotorcyclist = 2,
  kCyclist = 3,
  kBus = 4,
  kStatic = 5,
  kBackground = 6,
  kConstruction = 7,
  kRiderlessBicycle = 8,
  kUnknown = 9,
};
inline constexpr int kNumObjectTypes = 10;

// The model's actor type (OBJECT_TYPE_MAP_COMBINED; x_attr[..., 2]):
// vehicle/bus 0, pedestrian 1, motorcyclist/cyclist 2, everything else 3.
constexpr int32_t CombinedType(ObjectType t) {
  switch (t) {
    case ObjectType::kVehicle:
    case ObjectType::kBus:
      return 0;
    case ObjectType::kPedestrian:
      return 1;
    case ObjectType::kMotorcyclist:
    case ObjectType::kCyclist:
      return 2;
    default:
      return 3;
  }
}

// One frame of one track. Values of a frame with valid == false are never read
// (they may hold anything, NaN included).
struct TrackFrame {
  double x = 0.0;        // world frame, metres (box centre)
  double y = 0.0;
  double heading = 0.0;  // radians, counter-clockwise from world +x
  double vx = 0.0;       // world frame, m/s
  double vy = 0.0;
  bool valid = false;    // the object was observed in this frame
};

struct Track {
  // Track id as the model sees it: the official agent id is int(track_id) and 0
  // for the AV ("AV" in AV2). Unique within a SceneInput. The model compares
  // ids across steps (same instance), so keep a track's id stable over time.
  int64_t id = 0;
  // Default kVehicle (0), not kUnknown: every default value of SceneInput is
  // zero, so a static SceneInput is zero-initialised (.bss, no image bytes).
  ObjectType type = ObjectType::kVehicle;
  // frames[0] is the oldest frame of the window, frames[kHistoryFrames - 1] the
  // current one (the frame the prediction starts from).
  TrackFrame frames[kHistoryFrames];
};

struct LaneSegment {
  // Map lane-segment id; for the integrator's bookkeeping only (the model's
  // lane id is computed from the centerline, as in the official code).
  int64_t id = 0;
  // 20-point centerline in the world frame, in the direction of travel (AV2:
  // av2's compute_midpoint_line(left, right, num_interp_pts=20)).
  double centerline[kLanePoints][2] = {};
};

struct SceneInput {
  // Time of the window's end, seconds on the stream clock; it becomes the
  // model's `timestamp` (rounded to float32). The official AV2 value for the
  // window ending at frame index step-1 is step * 0.1 (computed in double):
  // 1.0, 2.0, ... 5.0 (to float32) for step = 10, 20, ... 50. Only
  // differences between steps matter to the model.
  double time_s = 0.0;

  // Tracks in a fixed order: agents other than the target become tokens in
  // this order (official: order of first appearance in the scenario). Tracks
  // not observed in the window may be left out; they never become tokens.
  int num_tracks = 0;
  Track tracks[kMaxTracks];

  // Lane segments in map order (official: the map's lane-segment order).
  int num_lanes = 0;
  LaneSegment lanes[kMaxLanes];

  // Track ids to predict this step.
  int num_targets = 0;
  int64_t target_ids[kMaxTargets] = {};

  // Back to the default state (every byte zero) in place: no temporary of
  // this size on the stack, and no -Wclass-memaccess as a memset by the
  // caller gives (the struct has default member initializers).
  void Clear() { std::memset(static_cast<void*>(this), 0, sizeof *this); }
};

}  // namespace scene
}  // namespace sharp
