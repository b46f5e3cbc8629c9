// Arithmetic shared by the preprocessing of every dataset (preprocess.cpp,
// preprocess_av1.cpp, preprocess_nuscenes.cpp): each function is one PyTorch
// expression of the official datasets, bit for bit on the reference platform
// (preprocess.h, preprocess_av1.h). The frame comes in two precisions: AV2
// rotates in float32 (sgemm), AV1 and nuScenes in float64 (dgemm); the
// overloads of Rotate / RadiusDistance on the frame type pick the official one.
#pragma once

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>

#include "sharp/scene/scene_input.h"

namespace sharp {
namespace scene {
namespace preset {

inline constexpr float kPiF = static_cast<float>(3.141592653589793);           // float32(np.pi)
inline constexpr float kTwoPiF = static_cast<float>(2.0 * 3.141592653589793);  // float32(2 * np.pi)
inline constexpr float kLaneIdPadding = 0.2345f;                               // collate_fn padding_value

// double -> float32 as torch's .float() (round to nearest even); false where
// the value is NaN, infinite or beyond the float32 range (a conversion that
// C++ leaves undefined).
inline bool ToFloat(double d, float* f) {
  if (!(std::fabs(d) <= static_cast<double>(FLT_MAX))) return false;
  *f = static_cast<float>(d);
  return true;
}

inline bool InWorld(double x, double y) {
  return std::fabs(x) <= kMaxWorldCoordinateM && std::fabs(y) <= kMaxWorldCoordinateM;
}

// The focal frame in float32 (AV2): rotate_mat = [[c, -s], [s, c]] of SLEEF's
// cos/sin of a float32 theta.
struct Frame32 {
  float ox, oy;  // origin
  float c, s;    // cos(theta), sin(theta)
};

// The focal frame in float64 (AV1, nuScenes): rotate_mat of a float64 theta.
struct Frame64 {
  double ox, oy;
  double c, s;
};

// torch.matmul(p - origin, rotate_mat): OpenBLAS sgemm accumulates k = 0, 1
// with FMA into a +0 accumulator (the +0 only decides the sign of a zero
// result, e.g. the target's own position).
inline void Rotate(const Frame32& f, float x, float y, float* rx, float* ry) {
  const float dx = x - f.ox;
  const float dy = y - f.oy;
  *rx = std::fma(dy, f.s, std::fma(dx, f.c, 0.0f));
  *ry = std::fma(dy, f.c, std::fma(dx, -f.s, 0.0f));
}

// torch.matmul(p.double() - origin, rotate_mat).to(torch.float32): the same
// order in dgemm, rounded once at the end.
inline void Rotate(const Frame64& f, double x, double y, float* rx, float* ry) {
  const double dx = x - f.ox;
  const double dy = y - f.oy;
  *rx = static_cast<float>(std::fma(dy, f.s, std::fma(dx, f.c, 0.0)));
  *ry = static_cast<float>(std::fma(dy, f.c, std::fma(dx, -f.s, 0.0)));
}

// torch.norm(v, dim=-1) of a float32 pair.
inline float Norm2(float x, float y) { return std::sqrt(std::fma(y, y, x * x)); }

// The agent radius distance torch.norm(p - origin, dim=-1): float32 for AV2,
// a float32 p against the float64 origin for AV1 / nuScenes.
inline float RadiusDistance(const Frame32& f, float x, float y) { return Norm2(x - f.ox, y - f.oy); }
inline double RadiusDistance(const Frame64& f, float x, float y) {
  const double dx = static_cast<double>(x) - f.ox;
  const double dy = static_cast<double>(y) - f.oy;
  return std::sqrt(std::fma(dy, dy, dx * dx));
}

// (h - theta + np.pi) % (2 * np.pi) - np.pi in float32; torch.remainder is
// fmod, then + divisor where the signs differ.
inline float WrapHeading(float h, float theta) {
  const float a = (h - theta) + kPiF;
  float m = std::fmod(a, kTwoPiF);
  if (m < 0.0f) m += kTwoPiF;  // (mod != 0) && (mod < 0): -0 stays
  return m - kPiF;
}

// The lane box rule: inside the open box |x'| < r, |y'| < r.
inline bool InBox(float x, float y, float r) { return x > -r && x < r && y > -r && y < r; }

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

// Sorts idx[0..n) by (key, index) and keeps the first k, in index order, in
// place (idx[0..k)). n is small (<= 512); std::sort does not allocate.
template <class Key>
void KeepNearest(int16_t* idx, int n, const Key* key, int k) {
  // cppcheck-suppress arrayIndexThenCheck ; a false positive: a < b is the tie-break of the order, not a bound
  std::sort(idx, idx + n, [key](int16_t a, int16_t b) { return key[a] < key[b] || (key[a] == key[b] && a < b); });
  std::sort(idx, idx + k);
}

// Per-frame plausibility (scene_input.h): the float32 displacement to the
// previous valid frame (null: none), `gap` frames of `frame_s` earlier,
// compared in float64 on the float32 positions (the values the model sees),
// squared: no rounding of a root.
inline bool PlausibleStep(const float* xy, const float* prev_xy, int gap, double frame_s) {
  if (prev_xy == nullptr) return true;
  const double dx = static_cast<double>(xy[0]) - static_cast<double>(prev_xy[0]);
  const double dy = static_cast<double>(xy[1]) - static_cast<double>(prev_xy[1]);
  const double limit = kMaxSpeedMps * frame_s * gap;
  return dx * dx + dy * dy <= limit * limit;
}

}  // namespace preset
}  // namespace scene
}  // namespace sharp
