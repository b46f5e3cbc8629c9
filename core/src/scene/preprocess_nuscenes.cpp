// Preprocessing of the nuScenes preset: see sharp/scene/preprocess_nuscenes.h.
// Each float expression names the official line (src/datamodules/
// nus_dataset.py) it reproduces.
#include "sharp/scene/preprocess_nuscenes.h"

#include <cmath>
#include <cstring>

#include "preset_common.h"
#include "sharp/scene/torch_math.h"

namespace sharp {
namespace scene {
namespace nuscenes {
namespace {

using preset::Frame64;
using preset::ToFloat;

constexpr double kRadius = 100.0;  // nus_stream.yaml radius
constexpr float kRadiusF = 100.0f;

bool Contains(const char* s, const char* sub) { return std::strstr(s, sub) != nullptr; }

}  // namespace

int32_t CategoryId(const char* n) {
  if (n == nullptr) return 5;
  // getCatId (nus_extractor.py L22-42), same tests in the same order.
  if (Contains(n, "vehicle.car")) return 0;
  if (Contains(n, "vehicle.ego")) return 0;
  if (Contains(n, "vehicle.bicycle")) return 2;
  if (Contains(n, "vehicle.other") || Contains(n, "vehicle.unknown") || Contains(n, "vehicle.bus.rigid") ||
      Contains(n, "vehicle.construction") || Contains(n, "vehicle.trailer")) {
    return 3;
  }
  if (Contains(n, "human")) return 1;
  if (Contains(n, "vehicle.truck")) return 3;
  if (Contains(n, "vehicle.motorcycle")) return 3;
  if (Contains(n, "animal")) return 4;
  if (Contains(n, "object") || Contains(n, "static.manmade")) return 4;
  return 5;
}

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
    if (tr.category < 0 || tr.category >= kActorTypes) return Status::kSceneBadObjectType;
    out.track_id[i] = tr.id;
    out.category[i] = tr.category;
    bool ok = true;
    int prev = -1;
    for (int t = 0; t < kHistoryFrames; ++t) {
      const TrackFrame& fr = tr.frames[t];
      out.valid[i][t] = fr.valid;
      out.xy[i][t][0] = out.xy[i][t][1] = 0.0f;  // the extractor's zeros where unobserved
      out.heading[i][t] = 0.0f;
      if (!fr.valid || !ok) continue;
      ok = ToFloat(fr.x, &out.xy[i][t][0]) && ToFloat(fr.y, &out.xy[i][t][1]) &&
           ToFloat(fr.heading, &out.heading[i][t]) && preset::InWorld(fr.x, fr.y) &&
           preset::PlausibleStep(out.xy[i][t], prev >= 0 ? out.xy[i][prev] : nullptr, t - prev, kFrameS);
      prev = t;
    }
    if (official) {
      out.end_valid[i] = tr.window_end_heading.valid;
      out.end_heading[i] = 0.0f;
      if (out.end_valid[i]) ok = ok && ToFloat(tr.window_end_heading.heading, &out.end_heading[i]);
    } else {
      out.end_valid[i] = out.valid[i][kHistoryFrames - 1];
      out.end_heading[i] = out.heading[i][kHistoryFrames - 1];
    }
    out.dropped[i] = !ok;
    if (!ok) {
      for (int t = 0; t < kHistoryFrames; ++t) {
        out.valid[i][t] = false;
        out.xy[i][t][0] = out.xy[i][t][1] = 0.0f;
        out.heading[i][t] = 0.0f;
      }
      out.end_valid[i] = false;
      out.end_heading[i] = 0.0f;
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
      const double x = lane.centerline[p][0], y = lane.centerline[p][1];
      if (!std::isfinite(x) || !std::isfinite(y)) return Status::kSceneNonFinite;
      if (!preset::InWorld(x, y)) return Status::kSceneLaneOutOfRange;
      out.lane_xy[l][p][0] = x;
      out.lane_xy[l][p][1] = y;
    }
    const double* p4 = out.lane_xy[l][4];
    const double* p5 = out.lane_xy[l][5];
    if (p4[0] == p5[0] && p4[1] == p5[1]) return Status::kSceneDegenerateLane;
    out.lane_id[l] = static_cast<float>(std::fabs(out.lane_xy[l][9][0] - out.lane_xy[l][9][1]));  // L76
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

  // L51-61: origin and theta (float32 values) in float64.
  const float ox = scene.xy[target][kLast][0];
  const float oy = scene.xy[target][kLast][1];
  const float theta = scene.heading[target][kLast];
  if (!(std::fabs(theta) < torch_math::kTrigArgLimit)) return Status::kSceneHeadingOutOfRange;
  const double theta_d = static_cast<double>(theta);
  Frame64 f{ox, oy, std::cos(theta_d), std::sin(theta_d)};

  // Lanes (L75-98): float64 points rotated, box rule, l_mask.
  int num_lanes = 0;
  for (int l = 0; l < scene.num_lanes; ++l) {
    uint32_t bits = 0;
    float dist = INFINITY;
    for (int p = 0; p < kLanePoints; ++p) {
      float x, y;
      preset::Rotate(f, scene.lane_xy[l][p][0], scene.lane_xy[l][p][1], &x, &y);
      if (preset::InBox(x, y, kRadiusF)) {
        bits |= 1u << p;
        dist = std::min(dist, preset::Norm2(x, y));
      }
    }
    ws.lane_valid_bits[l] = bits;
    ws.lane_dist[l] = dist;
    if (bits != 0) ws.lane_list[num_lanes++] = static_cast<int16_t>(l);
  }
  if (num_lanes == 0) return Status::kSceneNoLanes;

  // Agents (L62-65): valid at k - 1 and within the radius, in float64.
  int num_agents = 0;
  for (int i = -1; i < scene.num_tracks; ++i) {
    const int j = i < 0 ? target : i;
    if (i >= 0 && (j == target || !scene.valid[j][kLast])) continue;
    const double dist = preset::Distance(f, scene.xy[j][kLast][0], scene.xy[j][kLast][1]);
    if (i >= 0 && !(dist < kRadius)) continue;
    ws.agent_list[num_agents++] = static_cast<int16_t>(j);
    ws.agent_dist[j] = dist;
  }
  preset::Truncate(out, ws.agent_list, &num_agents, ws.agent_dist, ws.lane_list, &num_lanes, ws.lane_dist);

  // Agent tokens (L68-73, L100-119).
  for (int r = 0; r < num_agents; ++r) {
    const int j = ws.agent_list[r];
    float px[kHistoryFrames], py[kHistoryFrames];
    float* angles = out.x_angles + r * out.angle_steps;
    for (int t = 0; t < kHistoryFrames; ++t) {
      px[t] = py[t] = 0.0f;
      angles[t] = 0.0f;  // raw 0 where unobserved
      if (!scene.valid[j][t]) continue;
      preset::Rotate(f, scene.xy[j][t][0], scene.xy[j][t][1], &px[t], &py[t]);
      angles[t] = preset::WrapHeading(scene.heading[j][t], theta);
    }
    // The heading the model reads, x_angles[..., -1] (P6). Entries between
    // the window and the last (the official window's future frames) are not
    // read by the model; they repeat it.
    const float end = scene.end_valid[j] ? preset::WrapHeading(scene.end_heading[j], theta) : 0.0f;
    for (int a = out.angle_steps > kHistoryFrames ? kHistoryFrames : kLast; a < out.angle_steps; ++a) angles[a] = end;
    preset::FillAgentRow(out, r, scene.valid[j], px, py);
    out.x_type[r] = scene.category[j];
    out.agent_ids[r] = scene.track_id[j];
    out.agent_track_index[r] = static_cast<int16_t>(j);
  }
  preset::PadAgents(out, num_agents);

  // Lane tokens.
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
  *out.theta = theta;
  *out.timestamp = scene.timestamp;
  return Status::kOk;
}

}  // namespace detail
}  // namespace nuscenes
}  // namespace scene
}  // namespace sharp
