// Multi-agent scene metrics: see sharp/metrics/ma_metrics.h.
#include "sharp/metrics/ma_metrics.h"

#include <cmath>

namespace sharp::metrics {
namespace {

double Distance(const double* a, const double* b) {
  const double dx = a[0] - b[0];
  const double dy = a[1] - b[1];
  return std::sqrt(dx * dx + dy * dy);
}

bool Valid(const MaSceneView& s, int r) { return s.row_valid == nullptr || s.row_valid[r] != 0; }

// Every value the metrics read is finite (a NaN would silently win or lose a minimum).
bool AllFinite(const MaSceneView& s) {
  for (int k = 0; k < s.num_worlds; ++k) {
    if (!std::isfinite(s.pi[k])) return false;
  }
  for (int r = 0; r < s.num_rows; ++r) {
    if (!Valid(s, r)) continue;
    const double* t = s.target + static_cast<long>(r) * s.horizon * 2;
    for (int i = 0; i < 2 * s.horizon; ++i) {
      if (!std::isfinite(t[i])) return false;
    }
    for (int k = 0; k < s.num_worlds; ++k) {
      const double* y = s.y_hat + (static_cast<long>(k) * s.num_rows + r) * s.pred_steps * 2;
      for (int i = 0; i < 2 * s.horizon; ++i) {
        if (!std::isfinite(y[i])) return false;
      }
    }
  }
  return true;
}

}  // namespace

Status ComputeMaSceneMetrics(const MaSceneView& s, MaSceneMetrics* out) {
  if (out == nullptr || s.y_hat == nullptr || s.pi == nullptr || s.target == nullptr) {
    return Status::kInvalidArgument;
  }
  if (s.num_worlds < 1 || s.num_worlds > kMaxWorlds || s.num_rows < 1 || s.pred_steps < 1 || s.horizon < 1 ||
      s.horizon > s.pred_steps) {
    return Status::kInvalidArgument;
  }
  int agents = 0;
  for (int r = 0; r < s.num_rows; ++r) agents += Valid(s, r) ? 1 : 0;
  if (agents == 0 || !AllFinite(s)) return Status::kInvalidArgument;

  MaSceneMetrics m{};
  m.horizon = s.horizon;
  m.num_agents = agents;
  const int h = s.horizon;
  for (int k = 0; k < s.num_worlds; ++k) {
    double sum_ade = 0.0, sum_fde = 0.0;
    for (int r = 0; r < s.num_rows; ++r) {
      if (!Valid(s, r)) continue;
      const double* y = s.y_hat + (static_cast<long>(k) * s.num_rows + r) * s.pred_steps * 2;
      const double* t = s.target + static_cast<long>(r) * h * 2;
      double sum = 0.0;
      for (int i = 0; i < h; ++i) sum += Distance(y + 2 * i, t + 2 * i);
      sum_ade += sum / h;
      sum_fde += Distance(y + 2 * (h - 1), t + 2 * (h - 1));
    }
    m.avg_ade[k] = sum_ade / agents;
    m.avg_fde[k] = sum_fde / agents;
  }

  // softmax(pi) in float64: max-shifted, as torch.softmax.
  double max_logit = static_cast<double>(s.pi[0]);
  for (int k = 1; k < s.num_worlds; ++k) max_logit = std::fmax(max_logit, static_cast<double>(s.pi[k]));
  double denom = 0.0;
  for (int k = 0; k < s.num_worlds; ++k) {
    m.probability[k] = std::exp(static_cast<double>(s.pi[k]) - max_logit);
    denom += m.probability[k];
  }
  for (int k = 0; k < s.num_worlds; ++k) m.probability[k] /= denom;

  // Minima; strict '<' keeps the first world on ties (torch.argmin).
  m.best_world = 0;
  m.avg_min_ade = m.avg_ade[0];
  m.avg_brier_min_fde = m.avg_fde[0] + (1.0 - m.probability[0]) * (1.0 - m.probability[0]);
  for (int k = 1; k < s.num_worlds; ++k) {
    if (m.avg_fde[k] < m.avg_fde[m.best_world]) m.best_world = k;
    if (m.avg_ade[k] < m.avg_min_ade) m.avg_min_ade = m.avg_ade[k];
    const double brier = m.avg_fde[k] + (1.0 - m.probability[k]) * (1.0 - m.probability[k]);
    if (brier < m.avg_brier_min_fde) m.avg_brier_min_fde = brier;
  }
  m.avg_min_fde = m.avg_fde[m.best_world];

  m.missed = 0;
  for (int r = 0; r < s.num_rows; ++r) {
    if (!Valid(s, r)) continue;
    const double* y = s.y_hat + (static_cast<long>(m.best_world) * s.num_rows + r) * s.pred_steps * 2;
    const double* t = s.target + static_cast<long>(r) * h * 2;
    if (Distance(y + 2 * (h - 1), t + 2 * (h - 1)) > kActorMissThresholdM) ++m.missed;
  }
  m.actor_mr = static_cast<double>(m.missed) / agents;
  *out = m;
  return Status::kOk;
}

}  // namespace sharp::metrics
