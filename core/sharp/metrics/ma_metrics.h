// Multi-agent (scene-level) metrics of one scene, as the official SHARP code
// computes them (src/metrics/avg_min_ade.py, avg_min_fde.py, actor_mr.py,
// avg_brier_min_fde.py; called from pl_modules.py validation_step):
// avgMinADE, avgMinFDE, actorMR (2 m) and avgBrierMinFDE over the K worlds of
// the consistency module, and their official accumulation over scenes
// (MaMetricsSums). The formulas, the frames (with the official quirk of
// missing ground truth) and the precision: the comment above
// ComputeMaSceneMetrics below; docs/multi_agent.md section 3,
// docs/quirks.md.
//
// No heap, no exceptions, no global state; bounded work (K x R x H). Status:
// kInvalidArgument only (docs/robustness.md section 7.9).
#pragma once

#include <cstdint>

#include "sharp/status.h"

namespace sharp::metrics {

inline constexpr double kActorMissThresholdM = 2.0;  // actor_mr.py miss_threshold
inline constexpr int kMaxWorlds = 16;                // K capacity (the official model has 6)

// One scene, row-major arrays the caller owns.
struct MaSceneView {
  int num_worlds = 0;   // K, 1..kMaxWorlds
  int num_rows = 0;     // R >= 1 (rows of the scene, reference agent first)
  int pred_steps = 0;   // points per trajectory in y_hat (official T_f = 100)
  int horizon = 0;      // H, 1..pred_steps: the target length; points >= H are ignored
  const double* y_hat = nullptr;      // [K][R][pred_steps][2]: world k, row r
  const float* pi = nullptr;          // [K] world logits (consistency module's pi)
  const double* target = nullptr;     // [R][H][2], row r in the frame of y_hat's row r
  const uint8_t* row_valid = nullptr; // [R], nonzero = scored; null = every row scored
};

// Plain data without padding bytes (tests compare it with memcmp).
struct MaSceneMetrics {
  int32_t horizon;
  int32_t num_agents;  // |V|
  int32_t best_world;  // k* = argmin avgFDE (first on ties)
  int32_t missed;      // agents of V with fde[k*] > 2 m
  double avg_ade[kMaxWorlds];      // per world, over V (first K used)
  double avg_fde[kMaxWorlds];
  double probability[kMaxWorlds];  // softmax(pi), float64
  double avg_min_ade;
  double avg_min_fde;
  double avg_brier_min_fde;
  double actor_mr;  // missed / num_agents
};

// Input: the K worlds of one scene (the consistency module's y_hat, one
// trajectory per row agent and world) and each row agent's ground truth.
// With H the target length (official: min(100, frames after the split), the
// same for every row) and V the valid rows (official scored_mask =
// x_key_valid_mask of the rows):
//
//   ade[k][r]  = mean over t < H of |y_hat[k][r][t] - target[r][t]|
//   fde[k][r]  = |y_hat[k][r][H-1] - target[r][H-1]|
//   avgADE_k   = sum over r in V of ade[k][r] / |V|      (likewise avgFDE_k)
//   avgMinADE  = min_k avgADE_k,   avgMinFDE = min_k avgFDE_k
//   actorMR    : k* = argmin_k avgFDE_k (the FIRST minimum on ties, as
//                torch.argmin); missed = #{r in V : fde[k*][r] > 2 m};
//                actorMR = missed / |V|
//   avgBrierMinFDE = min_k (avgFDE_k + (1 - softmax(pi)_k)^2), softmax in
//                float64; the Brier term is added to EVERY world before the
//                minimum (so the world chosen need not be k*). "k = 6": all
//                K worlds, unsorted (MA metrics take no top-k).
//
// Frames: the official target is each row's own ground truth in that row's own
// frame, compared with that row's y_hat in the same frame. Distances do not
// depend on the frame, so any frame per row works as long as prediction and
// target share it (the world frame, say) -- with one official quirk:
// target_mask is NOT used, and the dataset writes (0, 0) for every future step
// without ground truth, i.e. the row agent's position at the current frame
// (its origin). A row whose track ends before H is therefore scored against
// "standing still at its origin" for the missing steps. The caller builds the
// target that way (sharp_replay does); this file only reads it.
//
// Precision: the official code runs in float32 (float64 only in the softmax,
// and its Brier sum is stored back into float32); this one runs in float64
// from the given values and uses sqrt (correctly rounded, so the bits do not
// depend on the C library except through exp in the softmax). The two agree
// to float32 rounding (relative ~1e-6); a world exactly tied with another
// resolves the same way (first index).
//
// kInvalidArgument: a null array, a count out of range, no valid row, or a
// non-finite value among those read (y_hat and target of valid rows up to H,
// every pi). `out` is written only on kOk.
Status ComputeMaSceneMetrics(const MaSceneView& scene, MaSceneMetrics* out);

// Accumulates scenes the way the official torchmetrics states do: the
// official metrics average avgMinADE, avgMinFDE and avgBrierMinFDE over
// scenes, while actorMR pools agents (sum of misses / sum of |V|).
struct MaMetricsSums {
  int64_t scenes = 0;
  double sum_avg_min_ade = 0.0;
  double sum_avg_min_fde = 0.0;
  double sum_avg_brier_min_fde = 0.0;
  int64_t missed = 0;
  int64_t agents = 0;

  void Add(const MaSceneMetrics& m) {
    ++scenes;
    sum_avg_min_ade += m.avg_min_ade;
    sum_avg_min_fde += m.avg_min_fde;
    sum_avg_brier_min_fde += m.avg_brier_min_fde;
    missed += m.missed;
    agents += m.num_agents;
  }
  // Means (NaN with no scene, as the official 0/0).
  double AvgMinAde() const { return sum_avg_min_ade / static_cast<double>(scenes); }
  double AvgMinFde() const { return sum_avg_min_fde / static_cast<double>(scenes); }
  double AvgBrierMinFde() const { return sum_avg_brier_min_fde / static_cast<double>(scenes); }
  double ActorMr() const { return static_cast<double>(missed) / static_cast<double>(agents); }
};

}  // namespace sharp::metrics
