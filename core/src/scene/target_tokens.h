// PreprocessTarget of every dataset (preprocess.cpp, preprocess_av1.cpp,
// preprocess_nuscenes.cpp): finding the target, the lane box rule, the agent
// radius rule, the outlier rule, the capacity rule (preprocess.h), and
// writing / padding the token rows as collate_fn does. PreprocessTargetWith
// (at the end) chains them; the dataset's own rules come from its traits
// (the focal frame in float32 or float64, the radii, the lane angle's pivot,
// the speed feature, the actor type, the headings), kept in its own file.
// Templates over the dataset's PreparedScene and scratch, whose shared members
// have the same names; T and P come from their arrays.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>

#include "preset_common.h"
#include "sharp/scene/preset_output_view.h"
#include "sharp/scene/torch_math.h"
#include "sharp/status.h"

namespace sharp {
namespace scene {
namespace preset {

template <class Prepared>
inline constexpr int kWindowOf = static_cast<int>(std::extent<decltype(Prepared::valid), 1>::value);
template <class Prepared>
inline constexpr int kPointsOf = static_cast<int>(std::extent<decltype(Prepared::lane_xy), 1>::value);

using detail::PresetOutputView;

// The target's row in the prepared scene, or why it has none.
template <class Prepared>
Status FindTarget(const Prepared& scene, int64_t target_id, int* target) {
  if (!scene.ready) return Status::kSceneNotPrepared;
  *target = -1;
  for (int i = 0; i < scene.num_tracks; ++i) {
    if (scene.track_id[i] == target_id) {
      *target = i;
      break;
    }
  }
  if (*target < 0) return Status::kSceneTargetNotFound;
  if (scene.dropped[*target]) return Status::kSceneBadTrack;
  // cppcheck-suppress compareBoolExpressionWithInt ; kWindowOf<Prepared> is a variable template, not a comparison
  if (!scene.valid[*target][kWindowOf<Prepared> - 1]) return Status::kSceneTargetNotObserved;
  return Status::kOk;
}

// Lanes: rotate, box rule, l_mask = any valid point. Kept lanes in input
// order in ws.lane_list; ws.lane_dist = the nearest valid point's distance
// (the truncation key). kWithBox: also ws.lane_box, the bounding box of the
// rotated points with invalid ones zeroed (still points for the outlier rule).
// Returns the number of kept lanes.
template <bool kWithBox, class Frame, class Prepared, class Scratch>
int SelectLanes(const Frame& f, const Prepared& scene, float radius, Scratch& ws) {
  constexpr int P = kPointsOf<Prepared>;
  int num_lanes = 0;
  for (int l = 0; l < scene.num_lanes; ++l) {
    uint32_t bits = 0;
    float dist = INFINITY;
    [[maybe_unused]] float box[4] = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (int p = 0; p < P; ++p) {
      float x, y;
      Rotate(f, static_cast<decltype(f.ox)>(scene.lane_xy[l][p][0]),
             static_cast<decltype(f.ox)>(scene.lane_xy[l][p][1]), &x, &y);
      if (InBox(x, y, radius)) {
        bits |= 1u << p;
        dist = std::min(dist, Norm2(x, y));
      } else {
        x = y = 0.0f;
      }
      if constexpr (kWithBox) {
        box[0] = std::min(box[0], x);
        box[1] = std::min(box[1], y);
        box[2] = std::max(box[2], x);
        box[3] = std::max(box[3], y);
      }
    }
    ws.lane_valid_bits[l] = bits;
    ws.lane_dist[l] = dist;
    if constexpr (kWithBox) {
      for (int k = 0; k < 4; ++k) ws.lane_box[l][k] = box[k];
    }
    if (bits != 0) ws.lane_list[num_lanes++] = static_cast<int16_t>(l);
  }
  return num_lanes;
}

// Agents: the target, then every other track valid at the current frame whose
// radius distance (the frame's precision) is < radius (strict), in input
// order; ws.agent_dist is the truncation key. kWithPosition: also
// ws.agent_xy, the rotated current position (for the outlier rule). Returns
// the number of agents.
template <bool kWithPosition, class Frame, class Prepared, class Scratch, class Dist>
int SelectAgents(const Frame& f, const Prepared& scene, int target, Dist radius, Scratch& ws) {
  static_assert(std::is_same_v<Dist, decltype(RadiusDistance(f, 0.0f, 0.0f))>,
                "the radius in the distance's precision");
  // cppcheck-suppress compareBoolExpressionWithInt ; kWindowOf<Prepared> is a variable template, not a comparison
  constexpr int kLast = kWindowOf<Prepared> - 1;
  int num_agents = 0;
  for (int i = -1; i < scene.num_tracks; ++i) {
    const int j = i < 0 ? target : i;
    if (i >= 0 && (j == target || !scene.valid[j][kLast])) continue;
    const Dist dist = RadiusDistance(f, scene.xy[j][kLast][0], scene.xy[j][kLast][1]);
    if (i >= 0 && !(dist < radius)) continue;
    ws.agent_list[num_agents++] = static_cast<int16_t>(j);
    ws.agent_dist[j] = dist;
    if constexpr (kWithPosition) {
      Rotate(f, static_cast<decltype(f.ox)>(scene.xy[j][kLast][0]), static_cast<decltype(f.ox)>(scene.xy[j][kLast][1]),
             &ws.agent_xy[j][0], &ws.agent_xy[j][1]);
    }
  }
  return num_agents;
}

inline constexpr float kOutlierDistance = 5.0f;  // nearest_dist < 5
inline constexpr int kCdistDirectMax = 25;       // torch.cdist: matrix-product form when r1 > 25 or r2 > 25
// Lanes whose bounding box is this far from an agent cannot hold a point
// nearer than 5 m (the cdist form errs by < 5 mm at 5 m for coordinates
// within 300 m), so they are skipped without changing a decision.
inline constexpr float kOutlierPruneDistance = 6.0f;

// Outlier rule (AV2, AV1): cdist(pos[:, -1], l_pos.view(-1, 2)).min(dim=1) < 5
// over the kept lanes' points (zeroed invalid points included), the target
// always kept; needs SelectLanes<true> and SelectAgents<true>. Compacts
// ws.agent_list and returns the number of agents kept.
template <class Frame, class Prepared, class Scratch>
int ApplyOutlierRule(const Frame& f, const Prepared& scene, int num_agents, int num_lanes, Scratch& ws) {
  constexpr int P = kPointsOf<Prepared>;
  const bool mm_form = num_agents > kCdistDirectMax || num_lanes * P > kCdistDirectMax;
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
      for (int p = 0; p < P; ++p) {
        float x = 0.0f, y = 0.0f;
        if (ws.lane_valid_bits[l] & (1u << p))
          Rotate(f, static_cast<decltype(f.ox)>(scene.lane_xy[l][p][0]),
                 static_cast<decltype(f.ox)>(scene.lane_xy[l][p][1]), &x, &y);
        const float d = mm_form ? CdistMm(ax, ay, a_sq, x, y) : CdistDirect(ax, ay, x, y);
        if (d < kOutlierDistance) {
          near = true;
          break;
        }
      }
    }
    if (near) ws.agent_list[kept++] = static_cast<int16_t>(j);
  }
  return kept;
}

// Capacity (preprocess.h): the official counts, then the nearest kept (the
// target always first), in input order.
template <int T, int P, class Scratch>
void Truncate(const PresetOutputView<T, P>& out, Scratch& ws, int* num_agents, int* num_lanes) {
  *out.official_num_agents = *num_agents;
  *out.official_num_lanes = *num_lanes;
  *out.agents_truncated = *num_agents > out.max_agents;
  *out.lanes_truncated = *num_lanes > out.max_lanes;
  *out.truncated = *out.agents_truncated || *out.lanes_truncated;
  if (*out.agents_truncated) {
    KeepNearest(ws.agent_list + 1, *num_agents - 1, ws.agent_dist, out.max_agents - 1);
    *num_agents = out.max_agents;
  }
  if (*out.lanes_truncated) {
    KeepNearest(ws.lane_list, *num_lanes, ws.lane_dist, out.max_lanes);
    *num_lanes = out.max_lanes;
  }
}

// x_angles[r][0 .. T): (h - theta + pi) mod 2pi - pi where the frame is valid,
// else the extractor's 0 (AV2, nuScenes).
template <int T, int P>
void WriteWindowHeadings(const PresetOutputView<T, P>& out, int r, const bool* valid, const float* heading,
                         float theta) {
  float* angles = out.x_angles + r * out.angle_steps;
  for (int t = 0; t < T; ++t) angles[t] = valid[t] ? WrapHeading(heading[t], theta) : 0.0f;
}

// Agent token row r of track j: rotated window positions (invalid frames keep
// the extractor's zeros), masks, diffs (0 unless both frames are valid; frame
// 0 is 0), x_velocity_diff from `speed` (null: no speed feature, 0), centers,
// type, id. x_angles is the dataset's.
template <int T, int P, class Frame, class Prepared>
void FillAgentRow(const PresetOutputView<T, P>& out, int r, const Frame& f, const Prepared& scene, int j,
                  const float* speed, int32_t type) {
  static_assert(kWindowOf<Prepared> == T, "the view's window is the scene's");
  const bool* valid = scene.valid[j];
  float px[size_t{T}], py[size_t{T}];
  bool any = false;
  for (int t = 0; t < T; ++t) {
    px[t] = py[t] = 0.0f;
    if (valid[t])
      Rotate(f, static_cast<decltype(f.ox)>(scene.xy[j][t][0]), static_cast<decltype(f.ox)>(scene.xy[j][t][1]), &px[t],
             &py[t]);
    out.x_valid_mask[r][t] = valid[t];
    any = any || valid[t];
  }
  out.x_positions_diff[r][0][0] = out.x_positions_diff[r][0][1] = 0.0f;
  for (int t = 1; t < T; ++t) {
    const bool both = valid[t] && valid[t - 1];  // diff_mask
    out.x_positions_diff[r][t][0] = both ? px[t] - px[t - 1] : 0.0f;
    out.x_positions_diff[r][t][1] = both ? py[t] - py[t - 1] : 0.0f;
  }
  if (out.x_velocity_diff != nullptr) {
    out.x_velocity_diff[r][0] = 0.0f;
    for (int t = 1; t < T; ++t) {
      const bool both = speed != nullptr && valid[t] && valid[t - 1];
      out.x_velocity_diff[r][t] = both ? speed[t] - speed[t - 1] : 0.0f;
    }
  }
  // cppcheck-suppress uninitvar ; a false positive: px and py were filled for every t < T above
  out.x_centers[r][0] = px[T - 1];
  // cppcheck-suppress uninitvar ; a false positive: px and py were filled for every t < T above
  out.x_centers[r][1] = py[T - 1];
  out.x_key_valid_mask[r] = any;
  out.x_type[r] = type;
  out.agent_ids[r] = scene.track_id[j];
  out.agent_track_index[r] = static_cast<int16_t>(j);
}

// collate_fn padding of agent rows [from, max).
template <int T, int P>
void PadAgents(const PresetOutputView<T, P>& out, int from) {
  for (int r = from; r < out.max_agents; ++r) {
    for (int t = 0; t < T; ++t) {
      out.x_positions_diff[r][t][0] = out.x_positions_diff[r][t][1] = 0.0f;
      if (out.x_velocity_diff != nullptr) out.x_velocity_diff[r][t] = 0.0f;
      out.x_valid_mask[r][t] = false;
    }
    for (int a = 0; a < out.angle_steps; ++a) out.x_angles[r * out.angle_steps + a] = 0.0f;
    out.x_key_valid_mask[r] = false;
    out.x_type[r] = 0;
    out.x_centers[r][0] = out.x_centers[r][1] = 0.0f;
    out.agent_ids[r] = 0;
    out.agent_track_index[r] = -1;
  }
}

// Lane token rows of the kept lanes, then collate_fn padding: every point
// rotated; center = (p[kPivot] + p[kPivot + 1]) * 0.5 and angle =
// atan2(p[kPivot + 1] - p[kPivot]) before invalid points are zeroed; the lane
// id of PrepareScene.
template <int kPivot, int T, int P, class Frame, class Prepared, class Scratch>
void WriteLanes(const PresetOutputView<T, P>& out, const Frame& f, const Prepared& scene, const Scratch& ws,
                int num_lanes) {
  static_assert(kPointsOf<Prepared> == P && kPivot + 1 < P, "the view's centerline is the scene's");
  for (int r = 0; r < num_lanes; ++r) {
    const int l = ws.lane_list[r];
    float x[size_t{P}], y[size_t{P}];
    for (int p = 0; p < P; ++p)
      Rotate(f, static_cast<decltype(f.ox)>(scene.lane_xy[l][p][0]),
             static_cast<decltype(f.ox)>(scene.lane_xy[l][p][1]), &x[p], &y[p]);
    // cppcheck-suppress uninitvar ; a false positive: the loop above filled x and y through Rotate
    out.lane_centers[r][0] = (x[kPivot] + x[kPivot + 1]) * 0.5f;
    // cppcheck-suppress uninitvar ; a false positive: the loop above filled x and y through Rotate
    out.lane_centers[r][1] = (y[kPivot] + y[kPivot + 1]) * 0.5f;
    out.lane_angles[r] = torch_math::Atan2(y[kPivot + 1] - y[kPivot], x[kPivot + 1] - x[kPivot]);
    const uint32_t bits = ws.lane_valid_bits[l];
    for (int p = 0; p < P; ++p) {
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
    for (int p = 0; p < P; ++p) {
      out.lane_positions[r][p][0] = out.lane_positions[r][p][1] = 0.0f;
      out.lane_valid_mask[r][p] = false;
    }
    out.lane_centers[r][0] = out.lane_centers[r][1] = 0.0f;
    out.lane_angles[r] = 0.0f;
    out.lane_key_valid_mask[r] = false;
    out.lane_ids[r] = kLaneIdPadding;
    out.lane_index[r] = -1;
  }
}

// The row counts and the frame of the result.
template <int T, int P>
void WriteFrame(const PresetOutputView<T, P>& out, int num_agents, int num_lanes, float ox, float oy, float theta,
                float timestamp) {
  *out.num_agents = num_agents;
  *out.num_lanes = num_lanes;
  out.origin[0] = ox;
  out.origin[1] = oy;
  *out.theta = theta;
  *out.timestamp = timestamp;
}

// The whole target step for dataset traits D, which give:
//   Frame                       Frame32 or Frame64 (the official rotation)
//   kLaneBox, kRadius           the box half-size (float32) and the agent
//                               radius (the radius distance's precision)
//   kOutlierRule, kLanePivot    whether the 5 m rule applies; the lane angle's points
//   Focal(scene, target, &f, &theta)   the frame and the float32 theta the
//                               model gets (a status where theta is unusable)
//   Speed(scene, j), Type(scene, j)    the speed feature (null: none), x_type
//   Headings(out, r, f, scene, j, theta)  x_angles of row r
template <class D, int T, int P, class Prepared, class Scratch>
Status PreprocessTargetWith(const Prepared& scene, int64_t target_id, Scratch& ws, const PresetOutputView<T, P>& out) {
  int target = -1;
  Status s = FindTarget(scene, target_id, &target);
  if (s != Status::kOk) return s;
  typename D::Frame f;
  float theta = 0.0f;
  s = D::Focal(scene, target, &f, &theta);
  if (s != Status::kOk) return s;

  int num_lanes = SelectLanes<D::kOutlierRule>(f, scene, D::kLaneBox, ws);
  if (num_lanes == 0) return Status::kSceneNoLanes;
  int num_agents = SelectAgents<D::kOutlierRule>(f, scene, target, D::kRadius, ws);
  *out.num_outliers = 0;
  if constexpr (D::kOutlierRule) {
    const int passed_radius = num_agents;
    num_agents = ApplyOutlierRule(f, scene, num_agents, num_lanes, ws);
    *out.num_outliers = passed_radius - num_agents;
  }
  Truncate(out, ws, &num_agents, &num_lanes);

  for (int r = 0; r < num_agents; ++r) {
    const int j = ws.agent_list[r];
    FillAgentRow(out, r, f, scene, j, D::Speed(scene, j), D::Type(scene, j));
    D::Headings(out, r, f, scene, j, theta);
  }
  PadAgents(out, num_agents);
  WriteLanes<D::kLanePivot>(out, f, scene, ws, num_lanes);
  // The origin is the target's float32 position in either frame.
  WriteFrame(out, num_agents, num_lanes, static_cast<float>(f.ox), static_cast<float>(f.oy), theta,
             scene.timestamp);
  return Status::kOk;
}

}  // namespace preset
}  // namespace scene
}  // namespace sharp
