// Multi-agent scene metrics (sharp/metrics/ma_metrics.h) against an independent
// NumPy implementation of the official formulas: tests/python/ma_metrics_cases.py
// builds the same cases with the same integer generator and printed kExpected
// below (`PYTHONPATH=codegen /usr/bin/python3 tests/python/ma_metrics_cases.py`);
// tests/python/test_ma_metrics_cases.py fails if this table and that script
// disagree, and checks the script against a float32 torch evaluation of the
// official formulas.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "sharp/metrics/ma_metrics.h"
#include "support/alloc_counter.h"

namespace {

using sharp::Status;
using sharp::metrics::ComputeMaSceneMetrics;
using sharp::metrics::MaMetricsSums;
using sharp::metrics::MaSceneMetrics;
using sharp::metrics::MaSceneView;

static_assert(sizeof(MaSceneMetrics) == 4 * 4 + 8 * (3 * sharp::metrics::kMaxWorlds + 4), "no padding: memcmp below");

struct Expected {
  const char* name;
  double avg_min_ade, avg_min_fde, avg_brier_min_fde;
  int best_world, missed, num_agents;
  double actor_mr;
};

// Printed by tests/python/ma_metrics_cases.py (do not edit by hand).
const Expected kExpected[] = {
    {"plain", 1.6775304182357862, 2.1179488170522647, 2.6909635251568953, 0, 1, 3, 0.33333333333333331},
    {"masked_row", 1.6251979453596939, 1.8155830034987412, 2.6589299196798191, 2, 1, 3, 0.33333333333333331},
    {"tie", 0.35355339059327379, 0.35355339059327379, 0.84558401317228693, 1, 0, 3, 0},
    {"brier", 0.70710678118654757, 0.70710678118654757, 1.0606602232852758, 2, 0, 2, 0},
    {"threshold", 2.0000000000004547, 2.0000000000004547, 2.8820783699322736, 0, 1, 2, 0.5},
    {"missing_future", 14.950541989227496, 43.107343473938329, 43.598099152854495, 4, 1, 3, 0.33333333333333331},
};

// The generator of ma_metrics_cases.py: exact binary fractions.
struct Lcg {
  uint64_t x;
  double Value(double scale) {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(static_cast<int64_t>((x >> 33) % 4001) - 2000) / scale;
  }
};

struct Case {
  int k = 0, r = 0, t = 0, h = 0;
  std::vector<double> y_hat;   // [K][R][T][2]
  std::vector<float> pi;       // [K]
  std::vector<double> target;  // [R][H][2]
  std::vector<uint8_t> valid;  // [R]
  double& Y(int kk, int rr, int tt, int c) { return y_hat[((static_cast<size_t>(kk) * r + rr) * t + tt) * 2 + c]; }
  double& Tg(int rr, int tt, int c) { return target[(static_cast<size_t>(rr) * h + tt) * 2 + c]; }
  MaSceneView View() const {
    MaSceneView v;
    v.num_worlds = k;
    v.num_rows = r;
    v.pred_steps = t;
    v.horizon = h;
    v.y_hat = y_hat.data();
    v.pi = pi.data();
    v.target = target.data();
    v.row_valid = valid.data();
    return v;
  }
};

Case MakeCase(uint64_t seed, int K, int R, int T, int H, std::vector<uint8_t> valid = {}) {
  Case c;
  c.k = K, c.r = R, c.t = T, c.h = H;
  Lcg g{seed};
  c.target.resize(static_cast<size_t>(R) * H * 2);
  for (int rr = 0; rr < R; ++rr) {
    for (int tt = 0; tt < H; ++tt) {
      c.Tg(rr, tt, 0) = g.Value(16.0);
      c.Tg(rr, tt, 1) = g.Value(16.0);
    }
  }
  c.y_hat.resize(static_cast<size_t>(K) * R * T * 2);
  for (int kk = 0; kk < K; ++kk) {
    for (int rr = 0; rr < R; ++rr) {
      for (int tt = 0; tt < T; ++tt) {
        const int b = tt < H - 1 ? tt : H - 1;
        c.Y(kk, rr, tt, 0) = c.Tg(rr, b, 0) + g.Value(768.0);
        c.Y(kk, rr, tt, 1) = c.Tg(rr, b, 1) + g.Value(768.0);
      }
    }
  }
  for (int kk = 0; kk < K; ++kk) c.pi.push_back(static_cast<float>(g.Value(1024.0)));
  c.valid = valid.empty() ? std::vector<uint8_t>(static_cast<size_t>(R), 1) : valid;
  return c;
}

// world kk := target + offset (every point; T == H).
void SetWorldToTarget(Case* c, int kk, double dx, double dy) {
  for (int rr = 0; rr < c->r; ++rr) {
    for (int tt = 0; tt < c->t; ++tt) {
      c->Y(kk, rr, tt, 0) = c->Tg(rr, tt, 0) + dx;
      c->Y(kk, rr, tt, 1) = c->Tg(rr, tt, 1) + dy;
    }
  }
}

// The cases of ma_metrics_cases.py cases(), same order and edits.
Case MakeNamed(const std::string& name) {
  if (name == "plain") return MakeCase(1, 6, 3, 5, 4);
  if (name == "masked_row") return MakeCase(2, 6, 4, 6, 6, {1, 1, 0, 1});
  if (name == "tie") {
    Case c = MakeCase(3, 6, 3, 4, 4);
    SetWorldToTarget(&c, 1, 0.25, 0.25);
    SetWorldToTarget(&c, 4, 0.25, 0.25);
    c.pi[4] = c.pi[1];
    return c;
  }
  if (name == "brier") {
    Case c = MakeCase(4, 6, 2, 3, 3);
    SetWorldToTarget(&c, 2, 0.5, 0.5);
    SetWorldToTarget(&c, 5, 0.75, 0.75);
    for (float& p : c.pi) p = -4.0f;
    c.pi[5] = 6.0f;
    return c;
  }
  if (name == "threshold") {
    Case c = MakeCase(5, 6, 2, 1, 1);
    for (int kk = 1; kk < 6; ++kk) SetWorldToTarget(&c, kk, 10.0, 10.0);
    c.Y(0, 0, 0, 0) = c.Tg(0, 0, 0) + 2.0;
    c.Y(0, 0, 0, 1) = c.Tg(0, 0, 1);
    c.Y(0, 1, 0, 0) = c.Tg(1, 0, 0);
    c.Y(0, 1, 0, 1) = c.Tg(1, 0, 1) + (2.0 + std::ldexp(1.0, -40));
    return c;
  }
  if (name == "missing_future") {
    Case c = MakeCase(6, 6, 3, 8, 8);
    for (int tt = 5; tt < 8; ++tt) c.Tg(1, tt, 0) = c.Tg(1, tt, 1) = 0.0;
    return c;
  }
  ADD_FAILURE() << "unknown case " << name;
  return Case{};
}

TEST(MaMetrics, MatchesNumpyImplementationOfOfficialFormulas) {
  for (const Expected& e : kExpected) {
    SCOPED_TRACE(e.name);
    const Case c = MakeNamed(e.name);
    MaSceneMetrics m;
    ASSERT_EQ(ComputeMaSceneMetrics(c.View(), &m), Status::kOk);
    // Same float64 formulas, summation order may differ: a few ulps.
    EXPECT_NEAR(m.avg_min_ade, e.avg_min_ade, 1e-12);
    EXPECT_NEAR(m.avg_min_fde, e.avg_min_fde, 1e-12);
    EXPECT_NEAR(m.avg_brier_min_fde, e.avg_brier_min_fde, 1e-12);
    EXPECT_EQ(m.best_world, e.best_world);
    EXPECT_EQ(m.missed, e.missed);
    EXPECT_EQ(m.num_agents, e.num_agents);
    EXPECT_DOUBLE_EQ(m.actor_mr, e.actor_mr);
    EXPECT_EQ(m.avg_min_fde, m.avg_fde[m.best_world]);
  }
}

TEST(MaMetrics, TieTakesTheFirstWorldAndBrierPicksItsOwnWorld) {
  MaSceneMetrics m;
  const Case tie = MakeNamed("tie");
  ASSERT_EQ(ComputeMaSceneMetrics(tie.View(), &m), Status::kOk);
  EXPECT_EQ(m.avg_fde[1], m.avg_fde[4]);  // a real tie
  EXPECT_EQ(m.best_world, 1);
  const Case brier = MakeNamed("brier");
  ASSERT_EQ(ComputeMaSceneMetrics(brier.View(), &m), Status::kOk);
  EXPECT_EQ(m.best_world, 2);
  // The Brier minimum is world 5's sum, not world 2's.
  EXPECT_DOUBLE_EQ(m.avg_brier_min_fde, m.avg_fde[5] + (1 - m.probability[5]) * (1 - m.probability[5]));
  EXPECT_GT(m.avg_fde[5], m.avg_fde[2]);
  double psum = 0;
  for (int k = 0; k < 6; ++k) psum += m.probability[k];
  EXPECT_NEAR(psum, 1.0, 1e-15);
}

TEST(MaMetrics, ReadsNothingOfMaskedRowsOrBeyondTheHorizon) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Case c = MakeNamed("masked_row");
  MaSceneMetrics want, got;
  ASSERT_EQ(ComputeMaSceneMetrics(c.View(), &want), Status::kOk);
  for (int kk = 0; kk < c.k; ++kk) {
    for (int tt = 0; tt < c.t; ++tt) c.Y(kk, 2, tt, 0) = c.Y(kk, 2, tt, 1) = nan;
  }
  for (int tt = 0; tt < c.h; ++tt) c.Tg(2, tt, 0) = nan;
  ASSERT_EQ(ComputeMaSceneMetrics(c.View(), &got), Status::kOk);
  EXPECT_EQ(std::memcmp(&want, &got, sizeof want), 0);

  Case p = MakeNamed("plain");  // T = 5, H = 4: point 4 is ignored
  ASSERT_EQ(ComputeMaSceneMetrics(p.View(), &want), Status::kOk);
  for (int kk = 0; kk < p.k; ++kk) {
    for (int rr = 0; rr < p.r; ++rr) p.Y(kk, rr, 4, 0) = nan;
  }
  ASSERT_EQ(ComputeMaSceneMetrics(p.View(), &got), Status::kOk);
  EXPECT_EQ(std::memcmp(&want, &got, sizeof want), 0);
}

TEST(MaMetrics, BadInputsAreRefusedAndOutputUntouched) {
  const Case base = MakeNamed("plain");
  MaSceneMetrics m;
  std::memset(&m, 0x5a, sizeof m);
  MaSceneMetrics untouched = m;
  auto refused = [&](const MaSceneView& v) {
    const Status s = ComputeMaSceneMetrics(v, &m);
    return s == Status::kInvalidArgument && std::memcmp(&m, &untouched, sizeof m) == 0;
  };
  EXPECT_EQ(ComputeMaSceneMetrics(base.View(), nullptr), Status::kInvalidArgument);
  MaSceneView v = base.View();
  v.y_hat = nullptr;
  EXPECT_TRUE(refused(v));
  v = base.View();
  v.pi = nullptr;
  EXPECT_TRUE(refused(v));
  v = base.View();
  v.target = nullptr;
  EXPECT_TRUE(refused(v));
  v = base.View();
  v.horizon = 6;  // > pred_steps
  EXPECT_TRUE(refused(v));
  v = base.View();
  v.horizon = 0;
  EXPECT_TRUE(refused(v));
  v = base.View();
  v.num_worlds = sharp::metrics::kMaxWorlds + 1;
  EXPECT_TRUE(refused(v));
  v = base.View();
  v.num_rows = 0;
  EXPECT_TRUE(refused(v));
  const uint8_t none[3] = {0, 0, 0};
  v = base.View();
  v.row_valid = none;  // the official 0 / 0
  EXPECT_TRUE(refused(v));

  Case c = MakeNamed("plain");
  c.Y(3, 1, 2, 1) = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(refused(c.View()));
  c = MakeNamed("plain");
  c.Tg(0, 3, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(refused(c.View()));
  c = MakeNamed("plain");
  c.pi[5] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(refused(c.View()));
}

TEST(MaMetrics, NullRowValidMeansEveryRowAndNoHeap) {
  const Case c = MakeNamed("plain");
  MaSceneView v = c.View();
  MaSceneMetrics a, b;
  ASSERT_EQ(ComputeMaSceneMetrics(v, &a), Status::kOk);
  v.row_valid = nullptr;
  sharp::testing::AllocationCounter counter;
  ASSERT_EQ(ComputeMaSceneMetrics(v, &b), Status::kOk);
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0);
}

TEST(MaMetrics, SumsAverageScenesAndPoolActors) {
  MaSceneMetrics a, b;
  const Case ca = MakeNamed("threshold");  // 1 of 2 missed
  const Case cb = MakeNamed("masked_row");  // 1 of 3 missed
  ASSERT_EQ(ComputeMaSceneMetrics(ca.View(), &a), Status::kOk);
  ASSERT_EQ(ComputeMaSceneMetrics(cb.View(), &b), Status::kOk);
  MaMetricsSums sums;
  sums.Add(a);
  sums.Add(b);
  EXPECT_EQ(sums.scenes, 2);
  EXPECT_DOUBLE_EQ(sums.AvgMinAde(), (a.avg_min_ade + b.avg_min_ade) / 2);
  EXPECT_DOUBLE_EQ(sums.AvgMinFde(), (a.avg_min_fde + b.avg_min_fde) / 2);
  EXPECT_DOUBLE_EQ(sums.AvgBrierMinFde(), (a.avg_brier_min_fde + b.avg_brier_min_fde) / 2);
  // Pooled over agents (2 / 5), not the mean of the scene rates ((1/2 + 1/3) / 2).
  EXPECT_DOUBLE_EQ(sums.ActorMr(), 2.0 / 5.0);
}

}  // namespace
