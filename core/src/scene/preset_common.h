// Arithmetic shared by the AV1 and nuScenes preprocessing (preprocess_av1.cpp,
// preprocess_nuscenes.cpp): each function is one PyTorch expression of the
// official datasets, bit for bit on the reference platform (preprocess_av1.h).
// The AV2 preprocessing keeps its own float32 versions (preprocess.cpp).
#pragma once

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>

#include "sharp/scene/preset_output_view.h"
#include "sharp/scene/scene_input.h"

namespace sharp {
namespace scene {
namespace preset {

inline constexpr float kPiF = static_cast<float>(3.141592653589793);           // float32(np.pi)
inline constexpr float kTwoPiF = static_cast<float>(2.0 * 3.141592653589793);  // float32(2 * np.pi)
inline constexpr float kLaneIdPadding = 0.2345f;                               // collate_fn padding_value

// double -> float32 as torch's .float(); false for NaN, Inf, beyond float32.
inline bool ToFloat(double d, float* f) {
  if (!(std::fabs(d) <= static_cast<double>(FLT_MAX))) return false;
  *f = static_cast<float>(d);
  return true;
}

inline bool InWorld(double x, double y) {
  return std::fabs(x) <= kMaxWorldCoordinateM && std::fabs(y) <= kMaxWorldCoordinateM;
}

// The focal frame in float64: rotate_mat = [[c, -s], [s, c]] of a float64 theta.
struct Frame64 {
  double ox, oy;
  double c, s;
};

// torch.matmul(p.double() - origin, rotate_mat).to(torch.float32): OpenBLAS
// dgemm accumulates k = 0, 1 with FMA into a +0 accumulator.
inline void Rotate(const Frame64& f, double x, double y, float* rx, float* ry) {
  const double dx = x - f.ox;
  const double dy = y - f.oy;
  *rx = static_cast<float>(std::fma(dy, f.s, std::fma(dx, f.c, 0.0)));
  *ry = static_cast<float>(std::fma(dy, f.c, std::fma(dx, -f.s, 0.0)));
}

// torch.norm(p - origin, dim=-1) of a float32 p and a float64 origin.
inline double Distance(const Frame64& f, float x, float y) {
  const double dx = static_cast<double>(x) - f.ox;
  const double dy = static_cast<double>(y) - f.oy;
  return std::sqrt(std::fma(dy, dy, dx * dx));
}

// torch.norm of a float32 pair (the lane truncation key, as AV2).
inline float Norm2(float x, float y) { return std::sqrt(std::fma(y, y, x * x)); }

// (h - theta + np.pi) % (2 * np.pi) - np.pi in float32 (torch.remainder).
inline float WrapHeading(float h, float theta) {
  const float a = (h - theta) + kPiF;
  float m = std::fmod(a, kTwoPiF);
  if (m < 0.0f) m += kTwoPiF;
  return m - kPiF;
}

inline bool InBox(float x, float y, float r) { return x > -r && x < r && y > -r && y < r; }

// Sorts idx[0..n) by (key, index) and keeps the first k, in index order.
template <class Key>
void KeepNearest(int16_t* idx, int n, const Key* key, int k) {
  std::sort(idx, idx + n, [key](int16_t a, int16_t b) { return key[a] < key[b] || (key[a] == key[b] && a < b); });
  std::sort(idx, idx + k);
}

// Per-frame plausibility (scene_input.h): the float32 displacement to the
// previous valid frame, `gap` frames of `frame_s` earlier, in float64, squared.
inline bool PlausibleStep(const float* xy, const float* prev_xy, int gap, double frame_s) {
  if (prev_xy == nullptr) return true;
  const double dx = static_cast<double>(xy[0]) - static_cast<double>(prev_xy[0]);
  const double dy = static_cast<double>(xy[1]) - static_cast<double>(prev_xy[1]);
  const double limit = kMaxSpeedMps * frame_s * gap;
  return dx * dx + dy * dy <= limit * limit;
}

// collate_fn padding of agent rows [from, max) and lane rows [from, max).
template <int T, int P>
void PadAgents(const detail::PresetOutputView<T, P>& out, int from) {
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

template <int T, int P>
void PadLanes(const detail::PresetOutputView<T, P>& out, int from) {
  for (int r = from; r < out.max_lanes; ++r) {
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

// One agent row: rotated window positions (px, py; 0 where invalid), masks,
// diffs (0 unless both frames are valid; frame 0 is 0), centers.
template <int T, int P>
void FillAgentRow(const detail::PresetOutputView<T, P>& out, int r, const bool* valid, const float* px,
                  const float* py) {
  bool any = false;
  for (int t = 0; t < T; ++t) {
    out.x_valid_mask[r][t] = valid[t];
    any = any || valid[t];
  }
  out.x_positions_diff[r][0][0] = out.x_positions_diff[r][0][1] = 0.0f;
  for (int t = 1; t < T; ++t) {
    const bool both = valid[t] && valid[t - 1];
    out.x_positions_diff[r][t][0] = both ? px[t] - px[t - 1] : 0.0f;
    out.x_positions_diff[r][t][1] = both ? py[t] - py[t - 1] : 0.0f;
  }
  if (out.x_velocity_diff != nullptr) {
    for (int t = 0; t < T; ++t) out.x_velocity_diff[r][t] = 0.0f;
  }
  out.x_centers[r][0] = px[T - 1];
  out.x_centers[r][1] = py[T - 1];
  out.x_key_valid_mask[r] = any;
}

// Capacity bookkeeping shared by both presets (preprocess.h's rule).
template <int T, int P>
void Truncate(const detail::PresetOutputView<T, P>& out, int16_t* agent_list, int* num_agents,
              const double* agent_dist, int16_t* lane_list, int* num_lanes, const float* lane_dist) {
  *out.official_num_agents = *num_agents;
  *out.official_num_lanes = *num_lanes;
  *out.agents_truncated = *num_agents > out.max_agents;
  *out.lanes_truncated = *num_lanes > out.max_lanes;
  *out.truncated = *out.agents_truncated || *out.lanes_truncated;
  if (*out.agents_truncated) {
    KeepNearest(agent_list + 1, *num_agents - 1, agent_dist, out.max_agents - 1);
    *num_agents = out.max_agents;
  }
  if (*out.lanes_truncated) {
    KeepNearest(lane_list, *num_lanes, lane_dist, out.max_lanes);
    *num_lanes = out.max_lanes;
  }
}

}  // namespace preset
}  // namespace scene
}  // namespace sharp
