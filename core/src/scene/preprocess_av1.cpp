// Preprocessing of the AV1 preset: see sharp/scene/preprocess_av1.h.
// Each float expression names the official line (src/datamodules/
// av1_dataset.py) it reproduces.
#include "sharp/scene/preprocess_av1.h"

#include <cmath>

#include "preset_common.h"
#include "sharp/scene/torch_math.h"

namespace sharp {
namespace scene {
namespace av1 {
namespace {

using preset::Frame64;
using preset::ToFloat;

constexpr double kRadius = 150.0;         // av1_stream.yaml radius
constexpr float kRadiusF = 150.0f;
constexpr float kOutlierDistance = 5.0f;  // nearest_dist < 5 (L112)
constexpr int kCdistDirectMax = 25;       // torch.cdist: matrix-product form when r1 > 25 or r2 > 25
constexpr float kOutlierPruneDistance = 6.0f;  // lanes farther than this cannot decide (preprocess.cpp)

// A point of the extractor's x_positions: float32, (0, 0) where unobserved.
bool PointToFloat(const PointFrame& p, float* xy, bool* ok) {
  xy[0] = xy[1] = 0.0f;
  if (!p.valid) return false;
  *ok = *ok && ToFloat(p.x, &xy[0]) && ToFloat(p.y, &xy[1]) && preset::InWorld(p.x, p.y);
  return true;
}

// torch.cdist for one pair (preprocess.cpp has the derivation).
inline float CdistMm(float ax, float ay, float a_sq, float px, float py) {
  const float p_sq = px * px + py * py;
  float acc = std::fma(-2.0f * ax, px, 0.0f);
  acc = std::fma(-2.0f * ay, py, acc);
  acc = acc + a_sq;
  acc = acc + p_sq;
  return std::sqrt(std::max(acc, 0.0f));
}
inline float CdistDirect(float ax, float ay, float px, float py) {
  const float dx = ax - px;
  const float dy = ay - py;
  return std::sqrt(std::fma(dy, dy, dx * dx));
}

}  // namespace

Status PrepareScene(const SceneInput& scene, PreparedScene& out) {
  out.ready = false;
  if (scene.num_tracks < 0 || scene.num_tracks > kMaxTracks) return Status::kSceneTooManyTracks;
  if (scene.num_lanes < 0 || scene.num_lanes > kMaxLanes) return Status::kSceneTooManyLanes;
  if (scene.num_targets < 0 || scene.num_targets > kMaxTargets) return Status::kSceneTooManyTargets;
  if (!ToFloat(scene.time_s, &out.timestamp)) return Status::kSceneNonFinite;
  if (!(std::fabs(scene.time_s) <= kMaxTimeS)) return Status::kSceneTimeOutOfRange;
  const bool official = scene.quirks == QuirkMode::kOfficialReplay;

  out.num_dropped = 0;
  for (int i = 0; i < scene.num_tracks; ++i) {
    const Track& tr = scene.tracks[i];
    out.track_id[i] = tr.id;
    bool ok = true;
    int prev = -1;
    int first = -1;
    for (int t = 0; t < kHistoryFrames; ++t) {
      out.valid[i][t] = PointToFloat(tr.frames[t], out.xy[i][t], &ok);
      if (!out.valid[i][t] || !ok) continue;
      ok = preset::PlausibleStep(out.xy[i][t], prev >= 0 ? out.xy[i][prev] : nullptr, t - prev, kFrameS);
      prev = t;
      if (first < 0) first = t;
    }
    if (official) {
      // L58-60: x_positions[0, 0] (the extractor's zeros where unobserved);
      // L77-80: window indices k - 1, k - 2.
      PointToFloat(tr.theta_anchor, out.anchor_xy[i], &ok);
      const bool a = PointToFloat(tr.heading_frames[0], out.head_xy[i][0], &ok);
      const bool b = PointToFloat(tr.heading_frames[1], out.head_xy[i][1], &ok);
      out.head_valid[i] = a && b;
    } else {
      // Causal: the first valid window frame; window frames 3 and 4 (= the
      // official values at k = 5, where the window starts at log frame 0).
      for (int c = 0; c < 2; ++c) {
        out.anchor_xy[i][c] = first >= 0 ? out.xy[i][first][c] : 0.0f;
        out.head_xy[i][0][c] = out.xy[i][kHistoryFrames - 2][c];
        out.head_xy[i][1][c] = out.xy[i][kHistoryFrames - 1][c];
      }
      out.head_valid[i] = out.valid[i][kHistoryFrames - 2] && out.valid[i][kHistoryFrames - 1];
    }
    out.dropped[i] = !ok;
    if (!ok) {  // no agent of any target: every frame invalid, values zero
      for (int t = 0; t < kHistoryFrames; ++t) {
        out.valid[i][t] = false;
        out.xy[i][t][0] = out.xy[i][t][1] = 0.0f;
      }
      out.head_valid[i] = false;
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
      if (!preset::InWorld(lane.centerline[p][0], lane.centerline[p][1])) return Status::kSceneLaneOutOfRange;
    }
    const float* p4 = out.lane_xy[l][4];
    const float* p5 = out.lane_xy[l][5];
    if (p4[0] == p5[0] && p4[1] == p5[1]) return Status::kSceneDegenerateLane;
    out.lane_id[l] = std::fabs(out.lane_xy[l][9][0] - out.lane_xy[l][9][1]);  // L86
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

  // L58-66: origin (float64 of float32), theta = atan2 of the float32 heading
  // vector in float64, rotate_mat in float64.
  const float ox = scene.xy[target][kLast][0];
  const float oy = scene.xy[target][kLast][1];
  const float hx = ox - scene.anchor_xy[target][0];
  const float hy = oy - scene.anchor_xy[target][1];
  const double theta = std::atan2(static_cast<double>(hy), static_cast<double>(hx));
  Frame64 f{ox, oy, std::cos(theta), std::sin(theta)};

  // Lanes (L86-108): rotate, box rule, l_mask.
  int num_lanes = 0;
  for (int l = 0; l < scene.num_lanes; ++l) {
    uint32_t bits = 0;
    float dist = INFINITY;
    float box[4] = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (int p = 0; p < kLanePoints; ++p) {
      float x, y;
      preset::Rotate(f, scene.lane_xy[l][p][0], scene.lane_xy[l][p][1], &x, &y);
      if (preset::InBox(x, y, kRadiusF)) {
        bits |= 1u << p;
        dist = std::min(dist, preset::Norm2(x, y));
      } else {
        x = y = 0.0f;
      }
      box[0] = std::min(box[0], x);
      box[1] = std::min(box[1], y);
      box[2] = std::max(box[2], x);
      box[3] = std::max(box[3], y);
    }
    ws.lane_valid_bits[l] = bits;
    ws.lane_dist[l] = dist;
    for (int k = 0; k < 4; ++k) ws.lane_box[l][k] = box[k];
    if (bits != 0) ws.lane_list[num_lanes++] = static_cast<int16_t>(l);
  }
  if (num_lanes == 0) return Status::kSceneNoLanes;

  // Agents (L67-68): valid at k - 1 and within the radius, in float64.
  int num_agents = 0;
  for (int i = -1; i < scene.num_tracks; ++i) {
    const int j = i < 0 ? target : i;
    if (i >= 0 && (j == target || !scene.valid[j][kLast])) continue;
    const double dist = preset::Distance(f, scene.xy[j][kLast][0], scene.xy[j][kLast][1]);
    if (i >= 0 && !(dist < kRadius)) continue;
    ws.agent_list[num_agents++] = static_cast<int16_t>(j);
    ws.agent_dist[j] = dist;
    preset::Rotate(f, scene.xy[j][kLast][0], scene.xy[j][kLast][1], &ws.agent_xy[j][0], &ws.agent_xy[j][1]);
  }

  // Outlier rule (L110-113), the target always kept.
  const bool mm_form = num_agents > kCdistDirectMax || num_lanes * kLanePoints > kCdistDirectMax;
  int kept = 1;
  for (int a = 1; a < num_agents; ++a) {
    const int j = ws.agent_list[a];
    const float ax = ws.agent_xy[j][0];
    const float ay = ws.agent_xy[j][1];
    const float a_sq = ax * ax + ay * ay;
    bool near = false;
    for (int k = 0; k < num_lanes && !near; ++k) {
      const int l = ws.lane_list[k];
      const float* b = ws.lane_box[l];
      const float gx = std::max(std::max(b[0] - ax, ax - b[2]), 0.0f);
      const float gy = std::max(std::max(b[1] - ay, ay - b[3]), 0.0f);
      if (gx >= kOutlierPruneDistance || gy >= kOutlierPruneDistance) continue;
      for (int p = 0; p < kLanePoints; ++p) {
        float x = 0.0f, y = 0.0f;
        if (ws.lane_valid_bits[l] & (1u << p)) preset::Rotate(f, scene.lane_xy[l][p][0], scene.lane_xy[l][p][1], &x, &y);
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
  preset::Truncate(out, ws.agent_list, &num_agents, ws.agent_dist, ws.lane_list, &num_lanes, ws.lane_dist);

  // Agent tokens.
  for (int r = 0; r < num_agents; ++r) {
    const int j = ws.agent_list[r];
    float px[kHistoryFrames], py[kHistoryFrames];
    for (int t = 0; t < kHistoryFrames; ++t) {
      px[t] = py[t] = 0.0f;  // L76: invalid frames keep the extractor's zeros
      if (scene.valid[j][t]) preset::Rotate(f, scene.xy[j][t][0], scene.xy[j][t][1], &px[t], &py[t]);
    }
    preset::FillAgentRow(out, r, scene.valid[j], px, py);
    // L77-80, L141: one heading, repeated.
    float head = 0.0f;
    if (scene.head_valid[j]) {
      float ax, ay, bx, by;
      preset::Rotate(f, scene.head_xy[j][0][0], scene.head_xy[j][0][1], &ax, &ay);
      preset::Rotate(f, scene.head_xy[j][1][0], scene.head_xy[j][1][1], &bx, &by);
      head = preset::WrapHeading(torch_math::Atan2(by - ay, bx - ax), 0.0f);
    }
    for (int a = 0; a < out.angle_steps; ++a) out.x_angles[r * out.angle_steps + a] = head;
    out.x_type[r] = 0;  // L140: x_attr zeros
    out.agent_ids[r] = scene.track_id[j];
    out.agent_track_index[r] = static_cast<int16_t>(j);
  }
  preset::PadAgents(out, num_agents);

  // Lane tokens (L87-108).
  for (int r = 0; r < num_lanes; ++r) {
    const int l = ws.lane_list[r];
    float x[kLanePoints], y[kLanePoints];
    for (int p = 0; p < kLanePoints; ++p) preset::Rotate(f, scene.lane_xy[l][p][0], scene.lane_xy[l][p][1], &x[p], &y[p]);
    out.lane_centers[r][0] = (x[4] + x[5]) * 0.5f;
    out.lane_centers[r][1] = (y[4] + y[5]) * 0.5f;
    out.lane_angles[r] = torch_math::Atan2(y[5] - y[4], x[5] - x[4]);
    const uint32_t bits = ws.lane_valid_bits[l];
    for (int p = 0; p < kLanePoints; ++p) {
      const bool v = (bits >> p) & 1u;
      out.lane_valid_mask[r][p] = v;
      out.lane_positions[r][p][0] = v ? x[p] : 0.0f;
      out.lane_positions[r][p][1] = v ? y[p] : 0.0f;
    }
    out.lane_key_valid_mask[r] = true;
    out.lane_ids[r] = scene.lane_id[l];
    out.lane_index[r] = static_cast<int16_t>(l);
  }
  preset::PadLanes(out, num_lanes);

  *out.num_agents = num_agents;
  *out.num_lanes = num_lanes;
  out.origin[0] = ox;
  out.origin[1] = oy;
  *out.theta = static_cast<float>(theta);  // L159: theta.float()
  *out.timestamp = scene.timestamp;
  return Status::kOk;
}

}  // namespace detail
}  // namespace av1
}  // namespace scene
}  // namespace sharp
