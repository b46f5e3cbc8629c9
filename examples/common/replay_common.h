// Pieces shared by the single-agent and the multi-agent replay of sharp_replay:
// the output hash, the golden check, and the SVG canvas with the scene layers
// (lanes, observed histories, scale bar). Host tool code (allocates).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "common/npy.h"
#include "common/scenario_file.h"
#include "sharp/engine_config.h"
#include "sharp/metrics/ma_metrics.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"

namespace sharp::tools {

inline constexpr int kReplayMaxTime = 10;  // prediction times 1 .. 10 s

// sharp_replay's command line.
struct ReplayOptions {
  std::string scenario;
  std::string weights;
  std::string svg_dir;
  std::string dump_dir;
  std::string golden;
  int last_time = kReplayMaxTime;
  bool last_time_given = false;
  bool multi_agent = false;
  bool large_capacity = false;  // sharp_replay --large-capacity (LargeReplayConfig)
  bool causal_quirks = false;   // sharp_replay --quirks causal (AV1 / nuScenes presets)
  bool quirks_given = false;
  bool help = false;
};

// sharp_replay --multi-agent (sharp_replay_ma.cpp); returns the exit status.
int ReplayMultiAgent(const ReplayOptions& opt, const Scenario& sc, const platform::AlignedFile& blob_file,
                     bool biased);

// sharp_replay of an AV1 / nuScenes blob (preset "av1" / "nus") on a scenario
// file of that dataset (sharp_replay_presets.cpp); returns the exit status.
int ReplayPreset(const ReplayOptions& opt, const Scenario& sc, const platform::AlignedFile& blob_file,
                 const std::string& preset, bool biased);

// printf into a std::string.
std::string Fmt(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

// FNV-1a 64 over native little-endian bytes.
struct Hasher {
  uint64_t h = kFnvOffset;
  template <class T>
  void Add(const T& v) {
    h = Fnv1a64(&v, sizeof v, h);
  }
  void Bytes(const void* p, size_t n) { h = Fnv1a64(p, n, h); }
};

// --golden FILE: the first line that is not empty and not a '#' comment holds
// 16 lower-case hex digits. Prints the comparison; returns 0 (match), 1
// (unreadable file) or 3 (mismatch).
int CheckGolden(const std::string& path, uint64_t hash, const char* tool);

// The end of every sharp_replay mode (AV2, --multi-agent, presets): opt.golden
// checked when given, then the last line `hash: <16 hex>`. Returns rc, or
// CheckGolden's status where that is not 0 (a golden mismatch wins over rc).
int FinishReplay(const ReplayOptions& opt, uint64_t hash, int rc);

// "timing: N steps, <what> mean M ms (min A, max B), 1 thread" (nothing when no step ran).
void PrintStepTiming(const std::vector<double>& step_ms, const std::string& what);

struct Box {
  double minx = 1e300, miny = 1e300, maxx = -1e300, maxy = -1e300;
  void Add(double x, double y);  // non-finite points are ignored
  bool empty() const { return !(minx <= maxx); }
};

// World -> pixel mapping of a square view.
class SvgCanvas {
 public:
  SvgCanvas(const Box& box, double width_px);
  double X(double x) const { return (x - box_.minx) * scale_; }
  double Y(double y) const { return (box_.maxy - y) * scale_; }
  double width() const { return width_; }
  double height() const { return height_; }
  double scale() const { return scale_; }
  // Appends " x,y" (no leading space for the first point).
  void Point(std::string* s, double x, double y) const;

 private:
  Box box_;
  double scale_, width_, height_;
};

// The view of `content` (falls back to the lanes, then the origin): a 15 m
// margin, squared to the longer side, at least 80 m across; 960 px wide.
SvgCanvas MakeCanvas(Box content, const Scenario& sc);

extern const char* const kTargetColors[6];

// <?xml ...><svg ...><title/><rect background/>; `caption_px` below the map.
void SvgOpen(std::string* o, const SvgCanvas& cv, double caption_px, const std::string& title);
// <g id="lanes">: every lane centerline.
void SvgLanes(std::string* o, const SvgCanvas& cv, const Scenario& sc);
// <g id="histories">: every track's observed window; the tracks in `highlight`
// (id, colour) drawn in their colour with a larger current-position dot.
void SvgHistories(std::string* o, const SvgCanvas& cv, const scene::SceneInput& scene,
                  const std::vector<std::pair<int64_t, const char*>>& highlight);
// A 20 m scale bar above the caption line y0.
void SvgScaleBar(std::string* o, const SvgCanvas& cv, double y0);
bool WriteTextFile(const std::string& path, const std::string& text, std::string* error);

// ---- the replay's targets, metrics and hash (sharp_replay and sharp_eval) ----

// Engine configurations of the replays: the focal and scored tracks of an AV2
// scenario (1 + a few) fit the 8 stream slots / rows with room to spare.
inline constexpr int kReplaySlots = 8;
template <bool Biased>
using ReplayConfig = Av2EngineConfig<64, 256, Biased, kReplaySlots>;
// sharp_replay --large-capacity: more agent and lane tokens per target, for
// scenes where the default truncates (a real AV2 log has up to 68 agents per
// target after the official filters; Av2Default keeps 64, the nearest). The
// sizes are build options (examples/CMakeLists.txt:
// -DSHARP_REPLAY_LARGE_MAX_AGENTS=..., -DSHARP_REPLAY_LARGE_MAX_LANES=...;
// defaults 128 / 256); the engine object grows with them (docs/presets_data.md).
#ifndef SHARP_REPLAY_LARGE_MAX_AGENTS
#define SHARP_REPLAY_LARGE_MAX_AGENTS 128
#endif
#ifndef SHARP_REPLAY_LARGE_MAX_LANES
#define SHARP_REPLAY_LARGE_MAX_LANES 256
#endif
template <bool Biased>
using LargeReplayConfig =
    Av2EngineConfig<SHARP_REPLAY_LARGE_MAX_AGENTS, SHARP_REPLAY_LARGE_MAX_LANES, Biased, kReplaySlots>;
inline constexpr int kMaRows = 8;
inline constexpr int kMaDefaultLastTime = 5;  // official MA split points 10 .. 50
template <bool Biased>
using MaReplayConfig = Av2MaEngineConfig<64, 256, kMaRows, Biased, kMaRows>;

// A target (single-agent) or row (multi-agent) of the replay.
struct TargetInfo {
  int64_t id;
  int track_index;   // into Scenario::tracks
  const char* role;  // "focal" / "scored"
};

// Single-agent targets: the focal track, then the scored tracks in file
// order, at most scene::kMaxTargets.
std::vector<TargetInfo> ReplayTargets(const Scenario& sc);
// Multi-agent rows in the official order: the focal track, then the scored
// tracks by track-id STRING (at most kMaRows are used; the caller truncates).
std::vector<TargetInfo> OfficialRows(const Scenario& sc);

// Single-agent metrics of one prediction (see sharp_replay.cpp's header).
inline constexpr double kMissThresholdM = 2.0;
struct TargetMetrics {
  int horizon = 0;  // 0: no ground truth, metrics undefined
  double ade1 = 0, fde1 = 0, ade6 = 0, fde6 = 0, brier6 = 0;
  int mr1 = 0, mr6 = 0;
};

// Ground truth of `track` from frame end_step on: consecutive states, at most tf.
std::vector<std::array<double, 2>> GroundTruth(const ScenarioTrack& track, int end_step, int tf);

template <class R>
TargetMetrics ComputeTargetMetrics(const R& r, const std::vector<std::array<double, 2>>& gt) {
  constexpr int K = R::kK;
  TargetMetrics m;
  const int h = static_cast<int>(gt.size());
  m.horizon = h;
  if (h == 0) return m;
  double ade[K], fde[K];
  for (int k = 0; k < K; ++k) {
    double sum = 0.0;
    for (int i = 0; i < h; ++i) {
      sum += std::hypot(r.trajectories[k][i][0] - gt[static_cast<size_t>(i)][0],
                        r.trajectories[k][i][1] - gt[static_cast<size_t>(i)][1]);
    }
    ade[k] = sum / h;
    fde[k] = std::hypot(r.trajectories[k][h - 1][0] - gt[static_cast<size_t>(h - 1)][0],
                        r.trajectories[k][h - 1][1] - gt[static_cast<size_t>(h - 1)][1]);
  }
  int order[K];
  for (int k = 0; k < K; ++k) order[k] = k;
  std::stable_sort(order, order + K, [&](int a, int b) { return r.probabilities[a] > r.probabilities[b]; });
  m.ade1 = ade[order[0]];
  m.fde1 = fde[order[0]];
  m.mr1 = fde[order[0]] > kMissThresholdM;
  int best = order[0];
  m.ade6 = ade[order[0]];
  m.mr6 = 1;
  for (int j = 0; j < K && j < 6; ++j) {
    const int k = order[j];
    m.ade6 = std::min(m.ade6, ade[k]);
    if (fde[k] < fde[best]) best = k;
    if (!(fde[k] > kMissThresholdM)) m.mr6 = 0;
  }
  m.fde6 = fde[best];
  const double p = static_cast<double>(r.probabilities[best]);
  m.brier6 = fde[best] + (1.0 - p) * (1.0 - p);
  return m;
}

// Single-agent hash of one step (sharp_replay's `hash:` bytes, see its
// header): the step part, then every target's part in row order.
template <class Result>
void HashStepHeader(const Result& res, Hasher* hs) {
  hs->Add(res.time_s);
  hs->Add(static_cast<int32_t>(res.status));
  hs->Add(static_cast<int32_t>(res.num_targets));
}
template <class R>
void HashTarget(const R& r, Hasher* hs) {
  constexpr int K = R::kK, Tf = R::kTf;
  hs->Add(r.track_id);
  hs->Add(static_cast<int32_t>(r.status));
  if (r.status != Status::kOk) return;
  hs->Add(static_cast<uint8_t>(r.new_stream));
  hs->Add(static_cast<uint8_t>(r.truncated));
  hs->Bytes(r.trajectories, sizeof(double) * K * Tf * 2);
  hs->Bytes(r.probabilities, sizeof(float) * K);
  hs->Add(static_cast<int32_t>(r.num_others));
  hs->Bytes(r.other_track_ids, sizeof(int64_t) * static_cast<size_t>(r.num_others));
  hs->Bytes(r.others, sizeof(double) * Tf * 2 * static_cast<size_t>(r.num_others));
}
template <class Result>
void HashStep(const Result& res, Hasher* hs) {
  HashStepHeader(res, hs);
  for (int t = 0; t < res.num_targets; ++t) HashTarget(res.targets[t], hs);
}

// Multi-agent hash of one step (sharp_replay --multi-agent's `hash:` bytes):
// the step part, every row's part, then (kOk) every world's part.
template <class Result>
void HashMaStepHeader(const Result& res, Hasher* hs) {
  hs->Add(res.time_s);
  hs->Add(static_cast<int32_t>(res.status));
  hs->Add(static_cast<int32_t>(res.num_rows));
  hs->Add(static_cast<int32_t>(res.bad_row));
}
template <class Result>
void HashMaRow(const Result& res, int r, Hasher* hs) {
  constexpr int K = Result::kK, Tf = Result::kTf;
  const auto& row = res.rows[r];
  hs->Add(row.track_id);
  hs->Add(static_cast<int32_t>(row.status));
  if (res.status != Status::kOk) return;
  hs->Add(static_cast<uint8_t>(row.new_stream));
  hs->Add(static_cast<uint8_t>(row.truncated));
  hs->Bytes(row.trajectories, sizeof(double) * K * Tf * 2);
  hs->Bytes(row.probabilities, sizeof(float) * K);
}
template <class Result>
void HashMaWorlds(const Result& res, Hasher* hs) {
  constexpr int K = Result::kK, Tf = Result::kTf;
  if (res.status != Status::kOk) return;
  for (int k = 0; k < K; ++k) {
    hs->Add(res.worlds[k].probability);
    hs->Add(res.worlds[k].logit);
    hs->Bytes(res.worlds[k].trajectories, sizeof(double) * Tf * 2 * static_cast<size_t>(res.num_rows));
  }
}
template <class Result>
void HashMaStep(const Result& res, Hasher* hs) {
  HashMaStepHeader(res, hs);
  for (int r = 0; r < res.num_rows; ++r) HashMaRow(res, r, hs);
  HashMaWorlds(res, hs);
}

// World-frame official MA target of a row: H points (see sharp_replay_ma.cpp).
void RowTarget(const ScenarioTrack& tr, int end_step, int h, const double origin[2], double* out);

// The MA metrics of an accepted step whose rows are `rows` (result row r =
// rows[r]): H = min(T_f, frames after the window). False when the step was
// refused, H is 0 or the metrics are undefined; *horizon is set either way.
template <class Result>
bool ComputeMaStepMetrics(const Result& res, const Scenario& sc, const std::vector<TargetInfo>& rows, int end_step,
                          metrics::MaSceneMetrics* m, int* horizon) {
  constexpr int K = Result::kK, Tf = Result::kTf;
  const int n = res.num_rows;
  const int h = std::min(Tf, sc.num_timesteps - end_step);
  *horizon = h;
  if (res.status != Status::kOk || h <= 0 || n <= 0) return false;
  std::vector<double> y(static_cast<size_t>(K) * n * Tf * 2), target(static_cast<size_t>(n) * h * 2);
  float pi[K];
  for (int k = 0; k < K; ++k) {
    pi[k] = res.worlds[k].logit;
    for (int r = 0; r < n; ++r) {
      std::copy(&res.worlds[k].trajectories[r][0][0], &res.worlds[k].trajectories[r][0][0] + Tf * 2,
                y.begin() + (static_cast<long>(k) * n + r) * Tf * 2);
    }
  }
  for (int r = 0; r < n; ++r) {
    RowTarget(sc.tracks[static_cast<size_t>(rows[static_cast<size_t>(r)].track_index)], end_step, h,
              res.rows[r].origin, &target[static_cast<size_t>(r) * h * 2]);
  }
  metrics::MaSceneView view;
  view.num_worlds = K;
  view.num_rows = n;
  view.pred_steps = Tf;
  view.horizon = h;
  view.y_hat = y.data();
  view.pi = pi;
  view.target = target.data();
  return metrics::ComputeMaSceneMetrics(view, m) == Status::kOk;
}

}  // namespace sharp::tools
