// NeRF positional encoding (mln.py's nerf_positional_encoding with its
// defaults: 6 log-spaced frequencies 2^0..2^5, no raw input):
//   out = [sin(2^0 p), cos(2^0 p), sin(2^1 p), cos(2^1 p), ...]
// where each sin/cos block covers all `n` values of p. Output width 2*n*F.
// Note nerf(0) = [0..0, 1..1, ...] is not zero.
#pragma once

namespace sharp::ops {

inline constexpr int kNerfFrequencies = 6;

constexpr int NerfWidth(int n, int frequencies = kNerfFrequencies) { return 2 * n * frequencies; }

void NerfEncode(const float* p, int n, float* out, int frequencies = kNerfFrequencies);

}  // namespace sharp::ops
