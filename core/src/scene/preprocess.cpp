// Preprocessing of one target: see sharp/scene/preprocess.h for what and why.
//
// Every float expression below reproduces one PyTorch kernel of the official
// code bit for bit (reference platform in preprocess.h); the comment on each
// names the official line. The core is compiled with -ffp-contract=off: a * b + c
// is two roundings, std::fma one.
#include "sharp/scene/preprocess.h"

#include <algorithm>
#include <cfloat>
#include <cmath>

#include "sharp/scene/torch_math.h"

namespace sharp {
namespace scene {
namespace {

constexpr float kRadius = 150.0f;         // Av2Dataset radius
constexpr float kOutlierDistance = 5.0f;  // nearest_dist < 5
constexpr int kCdistDirectMax = 25;       // torch.cdist: matrix-product form when r1 > 25 or r2 > 25
// Outlier rule: lanes whose bounding box is this far from an agent cannot hold
// a point nearer than 5 m (the cdist form errs by < 5 mm at 5 m for
// coordinates within 300 m), so they are skipped without changing a decision.
constexpr float kOutlierPruneDistance = 6.0f;
constexpr float kPiF = static_cast<float>(3.141592653589793);         // float32(np.pi)
constexpr float kTwoPiF = static_cast<float>(2.0 * 3.141592653589793);  // float32(2 * np.pi)
constexpr float kLaneIdPadding = 0.2345f;  // collate_fn padding_value

// double -> float32 as torch's .float() (round to nearest even); false where
// the value is NaN, infinite or beyond the float32 range (a conversion that
// C++ leaves undefined).
bool ToFloat(double d, float* f) {
  if (!(std::fabs(d) <= static_cast<double>(FLT_MAX))) return false;
  *f = static_cast<float>(d);
  return true;
}

// torch.norm(v, dim=-1) of a float32 pair.
inline float Norm2(float x, float y) { return std::sqrt(std::fma(y, y, x * x)); }

struct Frame {
  float ox, oy;  // origin
  float c, s;    // cos(theta), sin(theta)
  float theta;
};

// torch.matmul(p - origin, rotate_mat) with rotate_mat = [[c, -s], [s, c]]:
// OpenBLAS sgemm accumulates k = 0, 1 with FMA into a +0 accumulator (the +0
// only decides the sign of a zero result, e.g. the target's own position).
inline void Rotate(const Frame& f, float x, float y, float* rx, float* ry) {
  const float dx = x - f.ox;
  const float dy = y - f.oy;
  *rx = std::fma(dy, f.s, std::fma(dx, f.c, 0.0f));
  *ry = std::fma(dy, f.c, std::fma(dx, -f.s, 0.0f));
}

// (h - theta + np.pi) % (2 * np.pi) - np.pi in float32; torch.remainder is
// fmod, then + divisor where the signs differ.
inline float WrapHeading(float h, float theta) {
  const float a = (h - theta) + kPiF;
  float m = std::fmod(a, kTwoPiF);
  if (m < 0.0f) m += kTwoPiF;  // (mod != 0) && (mod < 0): -0 stays
  return m - kPiF;
}

inline bool InBox(float x, float y) { return x > -kRadius && x < kRadius && y > -kRadius && y < kRadius; }

// torch.cdist(a, p) for one pair, matrix-product form (_euclidean_dist):
// [-2a, |a|^2, 1] . [p, 1, |p|^2] in sgemm's order, clamp_min(0), sqrt.
inline float CdistMm(float ax, float ay, float a_sq, float px, float py) {
  const float p_sq = px * px + py * py;  // p.pow(2).sum(-1)
  float acc = std::fma(-2.0f * ax, px, 0.0f);
  acc = std::fma(-2.0f * ay, py, acc);
  acc = acc + a_sq;
  acc = acc + p_sq;
  return std::sqrt(std::max(acc, 0.0f));
}

// torch.cdist(a, p) for one pair, direct form.
inline float CdistDirect(float ax, float ay, float px, float py) {
  const float dx = ax - px;
  const float dy = ay - py;
  return std::sqrt(std::fma(dy, dy, dx * dx));
}

// Sorts idx[0..n) by (key, index) and returns the first k in index order, in
// place (idx[0..k)). n is small (<= 512); std::sort does not allocate.
void KeepNearest(int16_t* idx, int n, const float* key, int k) {
  std::sort(idx, idx + n, [key](int16_t a, int16_t b) { return key[a] < key[b] || (key[a] == key[b] && a < b); });
  std::sort(idx, idx + k);
}

// One valid frame of a track in float32 (xy, heading, speed), false where a
// value is NaN/Inf/beyond float32 or breaks a plausibility limit
// (scene_input.h). prev_xy: the previous valid frame (null: none), `gap`
// frames earlier. The displacement is compared in double on the float32
// positions (the values the model sees), squared: no rounding of a root.
bool PlausibleFrame(const TrackFrame& fr, const float* prev_xy, int gap, float* xy, float* heading, float* speed) {
  float vx, vy;
  if (!ToFloat(fr.x, &xy[0]) || !ToFloat(fr.y, &xy[1]) || !ToFloat(fr.heading, heading) || !ToFloat(fr.vx, &vx) ||
      !ToFloat(fr.vy, &vy)) {
    return false;
  }
  if (!(std::fabs(fr.x) <= kMaxWorldCoordinateM && std::fabs(fr.y) <= kMaxWorldCoordinateM)) return false;
  *speed = Norm2(vx, vy);  // torch.norm(velocity.float(), dim=1)
  if (!(*speed <= static_cast<float>(kMaxSpeedMps))) return false;
  if (prev_xy != nullptr) {
    const double dx = static_cast<double>(xy[0]) - static_cast<double>(prev_xy[0]);
    const double dy = static_cast<double>(xy[1]) - static_cast<double>(prev_xy[1]);
    const double limit = kMaxSpeedMps * 0.1 * gap;
    if (!(dx * dx + dy * dy <= limit * limit)) return false;
  }
  return true;
}

}  // namespace

Status PrepareScene(const SceneInput& scene, PreparedScene& out) {
  out.ready = false;
  if (scene.num_tracks < 0 || scene.num_tracks > kMaxTracks) return Status::kSceneTooManyTracks;
  if (scene.num_lanes < 0 || scene.num_lanes > kMaxLanes) return Status::kSceneTooManyLanes;
  if (scene.num_targets < 0 || scene.num_targets > kMaxTargets) return Status::kSceneTooManyTargets;
  if (!ToFloat(scene.time_s, &out.timestamp)) return Status::kSceneNonFinite;
  if (!(std::fabs(scene.time_s) <= kMaxTimeS)) return Status::kSceneTimeOutOfRange;

  out.num_dropped = 0;
  for (int i = 0; i < scene.num_tracks; ++i) {
    const Track& tr = scene.tracks[i];
    const int type = static_cast<int>(tr.type);
    if (type < 0 || type >= kNumObjectTypes) return Status::kSceneBadObjectType;
    out.track_id[i] = tr.id;
    out.combined_type[i] = CombinedType(tr.type);
    bool plausible = true;
    int prev = -1;  // the previous valid frame
    for (int t = 0; t < kHistoryFrames; ++t) {
      const TrackFrame& fr = tr.frames[t];
      out.valid[i][t] = fr.valid;
      out.xy[i][t][0] = out.xy[i][t][1] = 0.0f;  // the extractor's zeros where invalid
      out.heading[i][t] = 0.0f;
      out.speed[i][t] = 0.0f;
      if (!fr.valid || !plausible) continue;
      plausible = PlausibleFrame(fr, prev >= 0 ? out.xy[i][prev] : nullptr, t - prev, out.xy[i][t],
                                 &out.heading[i][t], &out.speed[i][t]);
      prev = t;
    }
    out.dropped[i] = !plausible;
    if (!plausible) {  // no agent of any target: every frame invalid, values zero
      for (int t = 0; t < kHistoryFrames; ++t) {
        out.valid[i][t] = false;
        out.xy[i][t][0] = out.xy[i][t][1] = 0.0f;
        out.heading[i][t] = 0.0f;
        out.speed[i][t] = 0.0f;
      }
      out.dropped_track_id[out.num_dropped++] = tr.id;
    }
  }
  for (int i = 0; i < scene.num_tracks; ++i) {
    for (int j = i + 1; j < scene.num_tracks; ++j) {
      if (scene.tracks[i].id == scene.tracks[j].id) return Status::kSceneDuplicateTrackId;
    }
  }

  for (int l = 0; l < scene.num_lanes; ++l) {
    const LaneSegment& lane = scene.lanes[l];
    for (int p = 0; p < kLanePoints; ++p) {
      if (!ToFloat(lane.centerline[p][0], &out.lane_xy[l][p][0]) ||
          !ToFloat(lane.centerline[p][1], &out.lane_xy[l][p][1])) {
        return Status::kSceneNonFinite;
      }
      if (!(std::fabs(lane.centerline[p][0]) <= kMaxWorldCoordinateM &&
            std::fabs(lane.centerline[p][1]) <= kMaxWorldCoordinateM)) {
        return Status::kSceneLaneOutOfRange;
      }
    }
    const float* p9 = out.lane_xy[l][9];
    const float* p10 = out.lane_xy[l][10];
    if (p9[0] == p10[0] && p9[1] == p10[1]) return Status::kSceneDegenerateLane;
    out.lane_id[l] = std::fabs(p9[0] - p9[1]);  // torch.abs(l_pos[:, 9, 0] - l_pos[:, 9, 1])
    if (!std::isfinite(out.lane_id[l])) return Status::kSceneNonFinite;
  }
  if (scene.num_lanes == 0) return Status::kSceneNoLanes;

  out.num_tracks = scene.num_tracks;
  out.num_lanes = scene.num_lanes;
  out.ready = true;
  return Status::kOk;
}

namespace detail {

Status PreprocessTarget(const PreparedScene& scene, int64_t target_id, PreprocessScratch& ws,
                        const OutputView& out) {
  constexpr int kLast = kHistoryFrames - 1;
  if (!scene.ready) return Status::kSceneNotPrepared;
  int target = -1;
  for (int i = 0; i < scene.num_tracks; ++i) {
    if (scene.track_id[i] == target_id) {
      target = i;
      break;
    }
  }
  if (target < 0) return Status::kSceneTargetNotFound;
  if (scene.dropped[target]) return Status::kSceneBadTrack;
  if (!scene.valid[target][kLast]) return Status::kSceneTargetNotObserved;

  // origin = x_positions[idx, step - 1], theta = x_angles[idx, step - 1].
  Frame f;
  f.ox = scene.xy[target][kLast][0];
  f.oy = scene.xy[target][kLast][1];
  f.theta = scene.heading[target][kLast];
  if (!(std::fabs(f.theta) < torch_math::kTrigArgLimit)) return Status::kSceneHeadingOutOfRange;
  f.c = torch_math::Cos(f.theta);
  f.s = torch_math::Sin(f.theta);

  // Lanes: rotate, box rule, l_mask = any valid point.
  int num_lanes = 0;
  for (int l = 0; l < scene.num_lanes; ++l) {
    uint32_t bits = 0;
    float dist = INFINITY;
    float box[4] = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (int p = 0; p < kLanePoints; ++p) {
      float x, y;
      Rotate(f, scene.lane_xy[l][p][0], scene.lane_xy[l][p][1], &x, &y);
      if (InBox(x, y)) {
        bits |= 1u << p;
        dist = std::min(dist, Norm2(x, y));
      } else {
        x = y = 0.0f;  // zeroed invalid point (still a point for the outlier rule)
      }
      box[0] = std::min(box[0], x);
      box[1] = std::min(box[1], y);
      box[2] = std::max(box[2], x);
      box[3] = std::max(box[3], y);
    }
    ws.lane_pass[l] = bits != 0;
    ws.lane_valid_bits[l] = bits;
    ws.lane_dist[l] = dist;
    for (int k = 0; k < 4; ++k) ws.lane_box[l][k] = box[k];
    if (bits != 0) ws.lane_list[num_lanes++] = static_cast<int16_t>(l);
  }
  if (num_lanes == 0) return Status::kSceneNoLanes;

  // Agents: the target, then valid at the last frame and within the radius.
  int num_agents = 0;
  for (int i = -1; i < scene.num_tracks; ++i) {
    const int j = i < 0 ? target : i;
    if (i >= 0 && (j == target || !scene.valid[j][kLast])) continue;
    const float dist = Norm2(scene.xy[j][kLast][0] - f.ox, scene.xy[j][kLast][1] - f.oy);
    if (i >= 0 && !(dist < kRadius)) continue;
    ws.agent_list[num_agents] = static_cast<int16_t>(j);
    ws.agent_dist[j] = dist;
    Rotate(f, scene.xy[j][kLast][0], scene.xy[j][kLast][1], &ws.agent_xy[j][0], &ws.agent_xy[j][1]);
    ++num_agents;
  }

  // Outlier rule: cdist(pos[:, 9], l_pos.view(-1, 2)).min(dim=1) < 5, the
  // target always kept.
  const bool mm_form = num_agents > kCdistDirectMax || num_lanes * kLanePoints > kCdistDirectMax;
  int kept = 1;
  for (int a = 1; a < num_agents; ++a) {
    const int j = ws.agent_list[a];
    const float ax = ws.agent_xy[j][0];
    const float ay = ws.agent_xy[j][1];
    const float a_sq = ax * ax + ay * ay;  // x1.pow(2).sum(-1)
    bool near = false;
    for (int k = 0; k < num_lanes && !near; ++k) {
      const int l = ws.lane_list[k];
      const float* b = ws.lane_box[l];
      const float gx = std::max(std::max(b[0] - ax, ax - b[2]), 0.0f);
      const float gy = std::max(std::max(b[1] - ay, ay - b[3]), 0.0f);
      if (gx >= kOutlierPruneDistance || gy >= kOutlierPruneDistance) continue;
      for (int p = 0; p < kLanePoints; ++p) {
        float x = 0.0f, y = 0.0f;
        if (ws.lane_valid_bits[l] & (1u << p)) Rotate(f, scene.lane_xy[l][p][0], scene.lane_xy[l][p][1], &x, &y);
        const float d = mm_form ? CdistMm(ax, ay, a_sq, x, y) : CdistDirect(ax, ay, x, y);
        if (d < kOutlierDistance) {
          near = true;
          break;
        }
      }
    }
    if (near) ws.agent_list[kept++] = static_cast<int16_t>(j);
  }
  num_agents = kept;

  // Capacity.
  *out.official_num_agents = num_agents;
  *out.official_num_lanes = num_lanes;
  *out.agents_truncated = num_agents > out.max_agents;
  *out.lanes_truncated = num_lanes > out.max_lanes;
  *out.truncated = *out.agents_truncated || *out.lanes_truncated;
  if (*out.agents_truncated) {
    KeepNearest(ws.agent_list + 1, num_agents - 1, ws.agent_dist, out.max_agents - 1);
    num_agents = out.max_agents;
  }
  if (*out.lanes_truncated) {
    KeepNearest(ws.lane_list, num_lanes, ws.lane_dist, out.max_lanes);
    num_lanes = out.max_lanes;
  }

  // Agent tokens.
  for (int r = 0; r < num_agents; ++r) {
    const int j = ws.agent_list[r];
    float px[kHistoryFrames], py[kHistoryFrames];
    bool any = false;
    for (int t = 0; t < kHistoryFrames; ++t) {
      const bool v = scene.valid[j][t];
      any = any || v;
      out.x_valid_mask[r][t] = v;
      if (v) {
        Rotate(f, scene.xy[j][t][0], scene.xy[j][t][1], &px[t], &py[t]);
        out.x_angles[r][t] = WrapHeading(scene.heading[j][t], f.theta);
      } else {
        px[t] = py[t] = 0.0f;  // not rotated: the extractor's zeros stay
        out.x_angles[r][t] = 0.0f;
      }
    }
    out.x_positions_diff[r][0][0] = out.x_positions_diff[r][0][1] = 0.0f;
    out.x_velocity_diff[r][0] = 0.0f;
    for (int t = 1; t < kHistoryFrames; ++t) {
      const bool both = scene.valid[j][t] && scene.valid[j][t - 1];  // diff_mask
      out.x_positions_diff[r][t][0] = both ? px[t] - px[t - 1] : 0.0f;
      out.x_positions_diff[r][t][1] = both ? py[t] - py[t - 1] : 0.0f;
      out.x_velocity_diff[r][t] = both ? scene.speed[j][t] - scene.speed[j][t - 1] : 0.0f;
    }
    out.x_centers[r][0] = px[kLast];
    out.x_centers[r][1] = py[kLast];
    out.x_key_valid_mask[r] = any;
    out.x_type[r] = scene.combined_type[j];
    out.agent_ids[r] = scene.track_id[j];
    out.agent_track_index[r] = static_cast<int16_t>(j);
  }
  for (int r = num_agents; r < out.max_agents; ++r) {  // collate_fn padding
    for (int t = 0; t < kHistoryFrames; ++t) {
      out.x_positions_diff[r][t][0] = out.x_positions_diff[r][t][1] = 0.0f;
      out.x_velocity_diff[r][t] = 0.0f;
      out.x_valid_mask[r][t] = false;
      out.x_angles[r][t] = 0.0f;
    }
    out.x_key_valid_mask[r] = false;
    out.x_type[r] = 0;
    out.x_centers[r][0] = out.x_centers[r][1] = 0.0f;
    out.agent_ids[r] = 0;
    out.agent_track_index[r] = -1;
  }

  // Lane tokens.
  for (int r = 0; r < num_lanes; ++r) {
    const int l = ws.lane_list[r];
    float x[kLanePoints], y[kLanePoints];
    for (int p = 0; p < kLanePoints; ++p) Rotate(f, scene.lane_xy[l][p][0], scene.lane_xy[l][p][1], &x[p], &y[p]);
    // l_pos[:, 9:11].mean(dim=1) and atan2(p10 - p9), before zeroing.
    out.lane_centers[r][0] = (x[9] + x[10]) * 0.5f;
    out.lane_centers[r][1] = (y[9] + y[10]) * 0.5f;
    out.lane_angles[r] = torch_math::Atan2(y[10] - y[9], x[10] - x[9]);
    const uint32_t bits = ws.lane_valid_bits[l];
    for (int p = 0; p < kLanePoints; ++p) {
      const bool v = (bits >> p) & 1u;
      out.lane_valid_mask[r][p] = v;
      out.lane_positions[r][p][0] = v ? x[p] : 0.0f;
      out.lane_positions[r][p][1] = v ? y[p] : 0.0f;
    }
    out.lane_key_valid_mask[r] = true;  // every kept lane has a valid point
    out.lane_ids[r] = scene.lane_id[l];
    out.lane_index[r] = static_cast<int16_t>(l);
  }
  for (int r = num_lanes; r < out.max_lanes; ++r) {
    for (int p = 0; p < kLanePoints; ++p) {
      out.lane_positions[r][p][0] = out.lane_positions[r][p][1] = 0.0f;
      out.lane_valid_mask[r][p] = false;
    }
    out.lane_centers[r][0] = out.lane_centers[r][1] = 0.0f;
    out.lane_angles[r] = 0.0f;
    out.lane_key_valid_mask[r] = false;
    out.lane_ids[r] = kLaneIdPadding;
    out.lane_index[r] = -1;
  }

  *out.num_agents = num_agents;
  *out.num_lanes = num_lanes;
  out.origin[0] = f.ox;
  out.origin[1] = f.oy;
  *out.theta = f.theta;
  *out.timestamp = scene.timestamp;
  return Status::kOk;
}

}  // namespace detail
}  // namespace scene
}  // namespace sharp
