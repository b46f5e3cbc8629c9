// Multi-agent metrics (sharp/metrics/ma_metrics.h) against the OFFICIAL metric
// code: tests/data/official_golden_ma/metrics/ holds scenes and the values the
// official src/metrics/ classes (AvgMinADE, AvgMinFDE, ActorMR,
// AvgBrierMinFDE) computed for them, called as pl_modules.py validation_step
// calls them (codegen/tools/make_official_ma_metric_goldens.py).
//
// Tolerance: the official values are float32 computations on float32 inputs,
// ours float64 on the same inputs. Every term is non-negative (distances, a
// squared Brier term), so nothing cancels and the float32 result is within
// n * FLT_EPSILON (relative) of the exact value, n = the number of float32
// roundings on the longest path: ~4 per distance (subtract, square, add,
// sqrt), H - 1 in the mean over time, R - 1 over rows, 1 division, 1 Brier
// add, plus S - 1 for a sum over S scenes. We allow n = H + R + S + 8 (about
// twice that bound, still < 1.5e-5 relative). Counts (agents, misses) are
// exact. Ties are built from binary fractions, so both sides tie exactly.
#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "sharp/metrics/ma_metrics.h"
#include "support/npy_lite.h"

namespace {

using sharp::Status;
using sharp::metrics::ComputeMaSceneMetrics;
using sharp::metrics::MaMetricsSums;
using sharp::metrics::MaSceneMetrics;
using sharp::metrics::MaSceneView;
using sharp::testing::NpyArray;

constexpr int kScenes = 12;  // scene_00 .. scene_11

std::string GoldenDir() { return std::string(SHARP_SOURCE_DIR) + "/tests/data/official_golden_ma/metrics"; }

std::map<std::string, NpyArray> ReadGolden(const std::string& name) {
  std::map<std::string, NpyArray> z;
  std::string why;
  EXPECT_TRUE(sharp::testing::ReadNpz(GoldenDir() + "/" + name, &z, &why)) << name << ": " << why;
  return z;
}

float Scalar(const std::map<std::string, NpyArray>& z, const std::string& key) {
  const NpyArray& a = z.at(key);
  EXPECT_EQ(a.descr, "<f4") << key;
  EXPECT_EQ(a.size(), 1) << key;
  return a.Data<float>()[0];
}

int64_t Int(const std::map<std::string, NpyArray>& z, const std::string& key) {
  const NpyArray& a = z.at(key);
  EXPECT_EQ(a.descr, "<i8") << key;
  return a.Data<int64_t>()[0];
}

// One stored scene: inputs widened to float64 (exactly) and the official values.
struct Scene {
  int k = 0, r = 0, t = 0, h = 0;
  std::vector<double> y_hat, target;
  std::vector<float> pi;
  std::vector<uint8_t> scored;
  float avg_min_ade = 0, avg_min_fde = 0, actor_mr = 0, avg_brier_min_fde = 0;
  int64_t missed = 0, agents = 0;

  MaSceneView View() const {
    MaSceneView v;
    v.num_worlds = k;
    v.num_rows = r;
    v.pred_steps = t;
    v.horizon = h;
    v.y_hat = y_hat.data();
    v.pi = pi.data();
    v.target = target.data();
    v.row_valid = scored.data();
    return v;
  }
};

Scene LoadScene(int i) {
  char name[32];
  std::snprintf(name, sizeof(name), "scene_%02d.npz", i);
  const auto z = ReadGolden(name);
  Scene s;
  if (z.empty()) return s;
  const NpyArray& y = z.at("y_hat");
  const NpyArray& tg = z.at("target");
  EXPECT_EQ(y.descr, "<f4");
  EXPECT_EQ(tg.descr, "<f4");
  EXPECT_EQ(z.at("pi").descr, "<f4");
  EXPECT_EQ(z.at("scored").descr, "|b1");
  EXPECT_EQ(y.shape.size(), 4u);
  EXPECT_EQ(tg.shape.size(), 3u);
  s.k = static_cast<int>(y.shape[0]);
  s.r = static_cast<int>(y.shape[1]);
  s.t = static_cast<int>(y.shape[2]);
  s.h = static_cast<int>(tg.shape[1]);
  EXPECT_EQ(tg.shape[0], s.r);
  s.y_hat.assign(y.Data<float>(), y.Data<float>() + y.size());
  s.target.assign(tg.Data<float>(), tg.Data<float>() + tg.size());
  s.pi.assign(z.at("pi").Data<float>(), z.at("pi").Data<float>() + z.at("pi").size());
  s.scored.assign(z.at("scored").Data<uint8_t>(), z.at("scored").Data<uint8_t>() + z.at("scored").size());
  s.avg_min_ade = Scalar(z, "avg_min_ade");
  s.avg_min_fde = Scalar(z, "avg_min_fde");
  s.actor_mr = Scalar(z, "actor_mr");
  s.avg_brier_min_fde = Scalar(z, "avg_brier_min_fde");
  s.missed = Int(z, "actor_mr_missed");
  s.agents = Int(z, "actor_mr_agents");
  return s;
}

std::vector<Scene> LoadScenes() {
  std::vector<Scene> v;
  for (int i = 0; i < kScenes; ++i) v.push_back(LoadScene(i));
  return v;
}

// The float32 rounding allowance of the header comment, as an absolute bound around `official`.
double Tolerance(double official, int h, int r, int scenes) {
  return (h + r + scenes + 8) * static_cast<double>(FLT_EPSILON) * std::fmax(std::fabs(official), 1e-30);
}

double worst_relative = 0.0;  // largest |ours - official| / |official| of the running test

// Beyond the worst-case bound per value, the worst over a test must stay at the level float32
// rounding actually reaches (a few FLT_EPSILON; observed 1.2), not merely within the bound.
void ReportWorst(const char* what) {
  EXPECT_LT(worst_relative, 8.0 * FLT_EPSILON) << what;
  std::printf("[ official ] %s: worst |ours - official| / |official| = %.3g (FLT_EPSILON %.3g)\n", what,
              worst_relative, static_cast<double>(FLT_EPSILON));
  worst_relative = 0.0;
}

void ExpectOfficial(double ours, double official, int h, int r, int scenes, const std::string& what) {
  EXPECT_NEAR(ours, official, Tolerance(official, h, r, scenes)) << what;
  if (official != 0.0) worst_relative = std::fmax(worst_relative, std::fabs(ours - official) / std::fabs(official));
}

TEST(MaMetricsOfficial, GoldensArePresentAndVaried) {
  const auto scenes = LoadScenes();
  ASSERT_EQ(scenes.size(), static_cast<size_t>(kScenes));
  int rows_min = 99, rows_max = 0, with_invalid = 0, h60 = 0, h100 = 0, with_misses = 0;
  for (const Scene& s : scenes) {
    ASSERT_EQ(s.k, 6);
    ASSERT_EQ(s.t, 100);
    rows_min = std::min(rows_min, s.r);
    rows_max = std::max(rows_max, s.r);
    with_invalid += s.agents < s.r ? 1 : 0;
    h60 += s.h == 60 ? 1 : 0;
    h100 += s.h == 100 ? 1 : 0;
    with_misses += s.missed > 0 ? 1 : 0;
  }
  EXPECT_EQ(rows_min, 1);
  EXPECT_EQ(rows_max, 8);
  EXPECT_GE(with_invalid, 3);
  EXPECT_GE(h60, 4);
  EXPECT_GE(h100, 4);
  EXPECT_GE(with_misses, 4);
}

TEST(MaMetricsOfficial, EachSceneEqualsTheOfficialMetrics) {
  const auto scenes = LoadScenes();
  for (int i = 0; i < static_cast<int>(scenes.size()); ++i) {
    const Scene& s = scenes[i];
    const std::string tag = "scene " + std::to_string(i);
    MaSceneMetrics m{};
    ASSERT_EQ(ComputeMaSceneMetrics(s.View(), &m), Status::kOk) << tag;
    EXPECT_EQ(m.num_agents, s.agents) << tag;
    EXPECT_EQ(m.missed, s.missed) << tag;
    ExpectOfficial(m.avg_min_ade, s.avg_min_ade, s.h, s.r, 1, tag + " avgMinADE");
    ExpectOfficial(m.avg_min_fde, s.avg_min_fde, s.h, s.r, 1, tag + " avgMinFDE");
    ExpectOfficial(m.avg_brier_min_fde, s.avg_brier_min_fde, s.h, s.r, 1, tag + " avgBrierMinFDE");
    ExpectOfficial(m.actor_mr, s.actor_mr, 1, 1, 1, tag + " actorMR");
  }
  ReportWorst("per scene");
}

// Exact ties (binary fractions): the FIRST world of the tie decides the misses, as torch.argmin.
TEST(MaMetricsOfficial, TiesAndTheMissThresholdDecideAsOfficially) {
  const auto scenes = LoadScenes();
  struct Pin {
    int scene, best_world, missed;
  };
  // scene 4: worlds 0 and 2 tie (2 m average), world 0 misses 2 of 3; scene 5: the same worlds
  // reordered (3 and 0), world 0 misses 1; scene 6: errors 2.001 (diagonal), 1.999, 2.0001,
  // 1.9999 and exactly 2.0 m: two misses; scene 10: worlds 1 and 4 identical.
  for (const Pin& p : {Pin{4, 0, 2}, Pin{5, 1, 1}, Pin{6, 0, 2}, Pin{10, 1, 0}}) {
    MaSceneMetrics m{};
    ASSERT_EQ(ComputeMaSceneMetrics(scenes[p.scene].View(), &m), Status::kOk);
    EXPECT_EQ(m.best_world, p.best_world) << "scene " << p.scene;
    EXPECT_EQ(m.missed, p.missed) << "scene " << p.scene;
    EXPECT_EQ(m.missed, scenes[p.scene].missed) << "scene " << p.scene;
  }
}

// One official metric call per scene (a validation batch of one scene, the engine's case), then
// the torchmetrics compute() of the accumulated states; and the number Lightning logs instead.
TEST(MaMetricsOfficial, AccumulationOverScenesEqualsTheOfficialStates) {
  const auto scenes = LoadScenes();
  const auto acc = ReadGolden("accumulated.npz");
  ASSERT_FALSE(acc.empty());
  MaMetricsSums sums;
  double sum_actor_mr = 0.0;
  int h_max = 0, r_max = 0;
  for (const Scene& s : scenes) {
    MaSceneMetrics m{};
    ASSERT_EQ(ComputeMaSceneMetrics(s.View(), &m), Status::kOk);
    sums.Add(m);
    sum_actor_mr += m.actor_mr;
    h_max = std::max(h_max, s.h);
    r_max = std::max(r_max, s.r);
  }
  const int n = static_cast<int>(scenes.size());
  ASSERT_EQ(sums.scenes, n);
  ExpectOfficial(sums.AvgMinAde(), Scalar(acc, "seq_avg_min_ade"), h_max, r_max, n, "avgMinADE");
  ExpectOfficial(sums.AvgMinFde(), Scalar(acc, "seq_avg_min_fde"), h_max, r_max, n, "avgMinFDE");
  ExpectOfficial(sums.AvgBrierMinFde(), Scalar(acc, "seq_avg_brier_min_fde"), h_max, r_max, n, "avgBrierMinFDE");
  // ActorMR's states pool agents: sum of misses / sum of scored agents.
  ExpectOfficial(sums.ActorMr(), Scalar(acc, "seq_actor_mr"), 1, 1, 1, "actorMR");

  // Lightning (log_dict on_epoch, batch_size=1) logs the MEAN of the per-call values. For the three
  // scene averages that is the same number; for actorMR it is the mean of per-scene miss rates,
  // which is not what the metric's own compute() gives: the two differ on these scenes.
  auto lightning = [&](const char* key) { return acc.at(key).Data<double>()[0]; };
  ExpectOfficial(sums.AvgMinAde(), lightning("seq_lightning_avg_min_ade"), h_max, r_max, n, "logged avgMinADE");
  ExpectOfficial(sum_actor_mr / n, lightning("seq_lightning_actor_mr"), 1, 1, n, "logged actorMR");
  EXPECT_GT(std::fabs(sums.ActorMr() - lightning("seq_lightning_actor_mr")), 0.01);
  ReportWorst("accumulated");
}

// A validation batch of several scenes in one call (padded to the largest R, as getScenario pads):
// its value equals MaMetricsSums over the batch's scenes, and so do the states after all batches.
TEST(MaMetricsOfficial, PaddedMultiSceneBatchesEqualTheSumsOfTheirScenes) {
  const auto scenes = LoadScenes();
  const auto acc = ReadGolden("accumulated.npz");
  ASSERT_FALSE(acc.empty());
  const NpyArray& batches = acc.at("batch_scenes");
  ASSERT_EQ(batches.descr, "<i4");
  ASSERT_EQ(batches.shape.size(), 2u);
  const int nb = static_cast<int>(batches.shape[0]), width = static_cast<int>(batches.shape[1]);
  ASSERT_GE(nb, 2);
  const char* keys[] = {"avg_min_ade", "avg_min_fde", "actor_mr", "avg_brier_min_fde"};
  for (const char* key : keys) ASSERT_EQ(acc.at(std::string("batch_") + key).size(), nb) << key;

  MaMetricsSums all;
  for (int b = 0; b < nb; ++b) {
    MaMetricsSums sums;
    int h = 0, r = 0;
    for (int j = 0; j < width; ++j) {
      const int i = batches.Data<int32_t>()[b * width + j];
      if (i < 0) continue;
      ASSERT_LT(i, static_cast<int>(scenes.size()));
      MaSceneMetrics m{};
      ASSERT_EQ(ComputeMaSceneMetrics(scenes[i].View(), &m), Status::kOk);
      sums.Add(m);
      all.Add(m);
      h = std::max(h, scenes[i].h);
      r = std::max(r, scenes[i].r);
    }
    const std::string tag = "batch " + std::to_string(b);
    auto official = [&](const char* key) { return acc.at(std::string("batch_") + key).Data<float>()[b]; };
    ExpectOfficial(sums.AvgMinAde(), official("avg_min_ade"), h, r, width, tag + " avgMinADE");
    ExpectOfficial(sums.AvgMinFde(), official("avg_min_fde"), h, r, width, tag + " avgMinFDE");
    ExpectOfficial(sums.ActorMr(), official("actor_mr"), 1, 1, 1, tag + " actorMR");
    ExpectOfficial(sums.AvgBrierMinFde(), official("avg_brier_min_fde"), h, r, width, tag + " avgBrierMinFDE");
  }
  const int n = static_cast<int>(all.scenes);
  ExpectOfficial(all.AvgMinAde(), Scalar(acc, "batched_avg_min_ade"), 100, 8, n, "all avgMinADE");
  ExpectOfficial(all.AvgMinFde(), Scalar(acc, "batched_avg_min_fde"), 100, 8, n, "all avgMinFDE");
  ExpectOfficial(all.ActorMr(), Scalar(acc, "batched_actor_mr"), 1, 1, 1, "all actorMR");
  ExpectOfficial(all.AvgBrierMinFde(), Scalar(acc, "batched_avg_brier_min_fde"), 100, 8, n, "all avgBrierMinFDE");
  ReportWorst("batched");
}

// Points past the horizon and invalid rows hold garbage in the goldens: changing them changes nothing.
TEST(MaMetricsOfficial, GarbagePastTheHorizonAndInInvalidRowsIsIgnored) {
  auto scenes = LoadScenes();
  for (int i : {2, 8}) {  // H = 60 with y_hat of 100 points; scene 2 has invalid rows 1 and 3
    Scene& s = scenes[i];
    ASSERT_EQ(s.h, 60);
    MaSceneMetrics before{}, after{};
    ASSERT_EQ(ComputeMaSceneMetrics(s.View(), &before), Status::kOk);
    for (int k = 0; k < s.k; ++k) {
      for (int r = 0; r < s.r; ++r) {
        for (int t = 0; t < s.t; ++t) {
          if (t >= s.h || !s.scored[r]) s.y_hat[((static_cast<size_t>(k) * s.r + r) * s.t + t) * 2] += 1e4;
        }
      }
    }
    ASSERT_EQ(ComputeMaSceneMetrics(s.View(), &after), Status::kOk);
    EXPECT_EQ(0, std::memcmp(&before, &after, sizeof(before))) << "scene " << i;
  }
}

}  // namespace
