#include "sharp/model/motion_aware_layer_norm.h"

#include "sharp/ops/layer_norm.h"
#include "sharp/ops/linear.h"
#include "sharp/ops/nerf.h"

namespace sharp::model {

void MlnCode(const MlnWeights& w, int dim, const float pose[kPoseValues], float* gamma, float* beta, Scratch s,
             ops::GemmScratch* gs) {
  float* code = s.Take(64);
  float* c = s.Take(static_cast<size_t>(dim));
  ops::NerfEncode(pose, kPoseValues, code);
  ops::Linear(w.reduce, code, w.reduce.in, 1, c, dim, gs, ops::Activation::kRelu);
  ops::Linear(w.gamma, c, dim, 1, gamma, dim, gs);
  ops::Linear(w.beta, c, dim, 1, beta, dim, gs);
}

void MlnApply(const float* gamma, const float* beta, int dim, const float* x, int rows, float* y) {
  ops::LayerNorm(x, dim, rows, dim, nullptr, nullptr, y, dim);
  for (int r = 0; r < rows; ++r) {
    float* yr = y + static_cast<size_t>(r) * static_cast<size_t>(dim);
    for (int i = 0; i < dim; ++i) yr[i] = gamma[i] * yr[i] + beta[i];
  }
}

}  // namespace sharp::model
