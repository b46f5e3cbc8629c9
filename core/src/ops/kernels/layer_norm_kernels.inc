// LayerNorm rows (sharp/ops/layer_norm.h). Part of a kernel set.
namespace {

typedef float F8 __attribute__((vector_size(32)));

inline F8 Load8(const float* p) {
  F8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

inline F8 Splat8(float s) { return F8{s, s, s, s, s, s, s, s}; }

// ((l0+l4)+(l2+l6)) + ((l1+l5)+(l3+l7)): the combine of reduce.h's SumFixed.
inline float Combine8(const F8& l) { return ((l[0] + l[4]) + (l[2] + l[6])) + ((l[1] + l[5]) + (l[3] + l[7])); }

// kRows rows at once, dim % 8 == 0. Per row the same operations in the same
// order as the one-row loop below (SumFixed's lane i % 8 partial sums, then
// SumSquaredDeviation's), so the same bits; interleaving the rows' serial
// sum chains is what makes it faster (one row's sums are latency-bound).
template <int kRows>
void LayerNormRows(const float* x, int ldx, int dim, const float* weight, const float* bias, float* y, int ldy,
                   float eps, float inv_dim) {
  const float* xr[size_t{kRows}];
  for (int r = 0; r < kRows; ++r) xr[r] = x + static_cast<long>(r) * ldx;
  F8 l[size_t{kRows}];
  for (int r = 0; r < kRows; ++r) l[r] = Splat8(0.0f);
  for (int i = 0; i < dim; i += 8) {
    for (int r = 0; r < kRows; ++r) l[r] += Load8(xr[r] + i);
  }
  F8 mean[size_t{kRows}];
  for (int r = 0; r < kRows; ++r) mean[r] = Splat8(Combine8(l[r]) * inv_dim);
  for (int r = 0; r < kRows; ++r) l[r] = Splat8(0.0f);
  for (int i = 0; i < dim; i += 8) {
    for (int r = 0; r < kRows; ++r) {
      const F8 d = Load8(xr[r] + i) - mean[r];
      l[r] += d * d;
    }
  }
  F8 rstd[size_t{kRows}];
  for (int r = 0; r < kRows; ++r) rstd[r] = Splat8(1.0f / std::sqrt(Combine8(l[r]) * inv_dim + eps));
  for (int r = 0; r < kRows; ++r) {
    float* yr = y + static_cast<long>(r) * ldy;
    for (int i = 0; i < dim; i += 8) {
      F8 t = (Load8(xr[r] + i) - mean[r]) * rstd[r];
      if (weight != nullptr) t = t * Load8(weight + i) + Load8(bias + i);
      std::memcpy(yr + i, &t, sizeof t);
    }
  }
}

}  // namespace

void LayerNorm(const float* x, int ldx, int rows, int dim, const float* weight, const float* bias, float* y,
               int ldy, float eps) {
  const float inv_dim = 1.0f / static_cast<float>(dim);
  int r = 0;
  if (dim % 8 == 0) {
    // In place (y == x) is safe: a group reads all its rows before writing any.
    for (; r + 8 <= rows; r += 8) {
      LayerNormRows<8>(x + static_cast<long>(r) * ldx, ldx, dim, weight, bias, y + static_cast<long>(r) * ldy, ldy,
                       eps, inv_dim);
    }
    for (; r + 4 <= rows; r += 4) {
      LayerNormRows<4>(x + static_cast<long>(r) * ldx, ldx, dim, weight, bias, y + static_cast<long>(r) * ldy, ldy,
                       eps, inv_dim);
    }
  }
  for (; r < rows; ++r) {
    const float* xr = x + static_cast<long>(r) * ldx;
    float* yr = y + static_cast<long>(r) * ldy;
    const float mean = SumFixed(xr, dim) * inv_dim;
    const float var = SumSquaredDeviation(xr, dim, mean) * inv_dim;
    const float rstd = 1.0f / std::sqrt(var + eps);  // IEEE sqrt: correctly rounded everywhere
    if (weight != nullptr) {
      for (int i = 0; i < dim; ++i) yr[i] = ((xr[i] - mean) * rstd) * weight[i] + bias[i];
    } else {
      for (int i = 0; i < dim; ++i) yr[i] = (xr[i] - mean) * rstd;
    }
  }
}

