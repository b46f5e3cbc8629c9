// sharp_replay --multi-agent: replays a sharp-scenario file through the
// multi-agent world-frame API (sharp/engine/multi_agent_engine.h).
//
//   sharp_replay SCENARIO_FILE --weights MA_BLOB --multi-agent [--svg DIR] [--dump DIR] [--golden FILE]
//                [--last-time T]
//
// Rows, in the official order (av2_dataset.py with ma: True): the focal track
// first, then the scored tracks (category 2) in lexicographic order of their
// track-id STRINGS (the official extractor collects them while iterating
// df.groupby("track_id")), at most 8. Prediction times t = 1 .. T s (default
// 5: the official MA split points 10, 20, 30, 40, 50; at most 10, and only
// while a frame after the window exists). One engine runs every step, so each
// agent is one stream over the replay and the consistency module sees the
// same rows at every step, as in the official streaming loop. A row track
// without a state in the window's last frame would be refused by the engine
// (the official model needs every row valid); the replay leaves it out of
// that step's rows and says so (it rejoins later with a fresh stream, or with
// its retained stream if it was away for at most 3 s).
//
// Per step: the step status and the wall time of MultiAgentWorldEngine::Step
// (one thread); per row its status, slot and stream state; then the MA
// metrics of the scene (sharp/metrics/ma_metrics.h, the official formulas):
//   horizon H = min(100, frames after the window): the official target length,
//   the same for every row; a row's future frames without a state count as
//   its current position (the official target is (0, 0) in the row frame
//   there: target_mask is not used), as do all frames of a row whose combined
//   object type is 3 (static/background/unknown: the official target_mask
//   zeroes them);
//   avgMinADE, avgMinFDE, actorMR (miss: FDE > 2 m in the world with the
//   smallest average FDE), avgBrierMinFDE (softmax of the world logits in
//   float64), and the world probabilities.
// The official evaluation uses the last step only: the summary prints it and
// the mean over the steps.
//
// --svg DIR writes DIR/step_<tt>.svg per step: lanes, histories, each row's
// ground truth (dashed), and the K worlds: world k's trajectories of all rows
// in colour k, opacity by the world's probability.
//
// --dump DIR writes per accepted step DIR/step_<tt>/: worlds.npy [K,R,T_f,2] f8
// (world k, row r, world frame), world_probabilities.npy [K] f4,
// world_logits.npy [K] f4, row_ids.npy [R] i8, frames.npy [R,3] f8 (each
// row's origin x, y and theta), rows_sa.npy [R,K,T_f,2] f8 and
// rows_sa_probabilities.npy [R,K] f4 (each row's single-agent modes).
//
// The last line is `hash: <16 hex digits>`: FNV-1a 64 over, for every step in
// order: time_s (f8), status (i32), num_rows (i32), bad_row (i32); per row:
// track_id (i8), status (i32), and when the step is kOk: new_stream (u1),
// truncated (u1), trajectories (K*T_f*2 f8), probabilities (K f4); then, when
// kOk, per world: probability (f4), logit (f4), trajectories (R*T_f*2 f8).
// Exit status as the single-agent replay (0, 1 bad input or a refused step,
// 2 usage, 3 hash differs from the golden).
#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "common/npy.h"
#include "common/replay_common.h"
#include "common/scenario_file.h"
#include "common/tool_files.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine_config.h"
#include "sharp/metrics/ma_metrics.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "sharp_platform/clock.h"

namespace sharp::tools {
namespace {

const char* const kWorldColors[] = {"#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
                                    "#e377c2", "#17becf"};

using Row = TargetInfo;  // rows and their order: common/replay_common.h

NpyArray Array(NpyDtype dtype, const std::vector<int64_t>& shape, const void* values) {
  NpyArray a;
  a.dtype = dtype;
  a.shape = shape;
  const size_t bytes = static_cast<size_t>(a.NumElements()) * NpyItemSize(dtype);
  a.data.resize(bytes);
  if (bytes) std::memcpy(a.data.data(), values, bytes);
  return a;
}

template <class Result>
bool DumpStep(const std::string& dir, const Result& res, std::string* error) {
  constexpr int K = Result::kK, Tf = Result::kTf;
  const int n = res.num_rows;
  if (!MakeDir(dir, error)) return false;
  std::vector<double> worlds, frames, sa;
  std::vector<float> wp, wl, sap;
  std::vector<int64_t> ids;
  for (int k = 0; k < K; ++k) {
    wp.push_back(res.worlds[k].probability);
    wl.push_back(res.worlds[k].logit);
    for (int r = 0; r < n; ++r) {
      const double* t = &res.worlds[k].trajectories[r][0][0];
      worlds.insert(worlds.end(), t, t + Tf * 2);
    }
  }
  for (int r = 0; r < n; ++r) {
    const auto& row = res.rows[r];
    ids.push_back(row.track_id);
    frames.insert(frames.end(), {row.origin[0], row.origin[1], row.theta});
    sa.insert(sa.end(), &row.trajectories[0][0][0], &row.trajectories[0][0][0] + K * Tf * 2);
    sap.insert(sap.end(), row.probabilities, row.probabilities + K);
  }
  const std::string p = dir + "/";
  return WriteNpy(p + "worlds.npy", Array(NpyDtype::kFloat64, {K, n, Tf, 2}, worlds.data()), error) &&
         WriteNpy(p + "world_probabilities.npy", Array(NpyDtype::kFloat32, {K}, wp.data()), error) &&
         WriteNpy(p + "world_logits.npy", Array(NpyDtype::kFloat32, {K}, wl.data()), error) &&
         WriteNpy(p + "row_ids.npy", Array(NpyDtype::kInt64, {n}, ids.data()), error) &&
         WriteNpy(p + "frames.npy", Array(NpyDtype::kFloat64, {n, 3}, frames.data()), error) &&
         WriteNpy(p + "rows_sa.npy", Array(NpyDtype::kFloat64, {n, K, Tf, 2}, sa.data()), error) &&
         WriteNpy(p + "rows_sa_probabilities.npy", Array(NpyDtype::kFloat32, {n, K}, sap.data()), error);
}

template <class Result>
bool WriteMaSvg(const std::string& path, const Scenario& sc, const sharp::scene::SceneInput& scene, int end_step,
                const std::vector<Row>& rows, const Result& res, std::string* error) {
  constexpr int K = Result::kK, Tf = Result::kTf, T = sharp::scene::kHistoryFrames;
  const bool ok = res.status == Status::kOk;
  Box box;
  for (const Row& row : rows) {
    const ScenarioTrack& tr = sc.tracks[static_cast<size_t>(row.track_index)];
    for (int f = end_step - T; f < end_step + Tf; ++f) {
      const ScenarioState* s = tr.At(f);
      if (s) box.Add(s->x, s->y);
    }
  }
  if (ok) {
    for (int k = 0; k < K; ++k) {
      for (int r = 0; r < res.num_rows; ++r) {
        const auto& rr = res.rows[r];
        for (int i = 0; i < Tf; ++i) {
          const double x = res.worlds[k].trajectories[r][i][0], y = res.worlds[k].trajectories[r][i][1];
          if ((x - rr.origin[0]) * (x - rr.origin[0]) + (y - rr.origin[1]) * (y - rr.origin[1]) < 150.0 * 150.0) {
            box.Add(x, y);
          }
        }
      }
    }
  }
  const SvgCanvas cv = MakeCanvas(box, sc);
  std::string o;
  SvgOpen(&o, cv, 70.0,
          Fmt("SHARP multi-agent replay: scenario %s, t = %d s (observed frames %d-%d), %d rows", sc.scenario_id.c_str(),
              end_step / 10, end_step - T, end_step - 1, res.num_rows));
  SvgLanes(&o, cv, sc);

  // World k: every row's trajectory in world k, colour k.
  o += "<g id=\"worlds\" fill=\"none\" stroke-linecap=\"round\" stroke-linejoin=\"round\">\n";
  if (ok) {
    float pmax = 0.0f;
    for (int k = 0; k < K; ++k) pmax = std::max(pmax, res.worlds[k].probability);
    for (int k = 0; k < K; ++k) {
      const double p = res.worlds[k].probability;
      const double rel = pmax > 0.0f ? p / pmax : 0.0;
      const char* color = kWorldColors[k % 8];
      o += Fmt("<g id=\"world-%d\" stroke=\"%s\" stroke-opacity=\"%.3f\" stroke-width=\"%.2f\">"
               "<title>world %d, p = %.3f</title>\n",
               k, color, 0.15 + 0.85 * rel, 1.0 + 4.0 * p, k, p);
      for (int r = 0; r < res.num_rows; ++r) {
        std::string pts;
        for (int i = 0; i < Tf; ++i) cv.Point(&pts, res.worlds[k].trajectories[r][i][0], res.worlds[k].trajectories[r][i][1]);
        o += Fmt("<polyline points=\"%s\"><title>world %d, row %d: track %" PRId64 "</title></polyline>\n",
                 pts.c_str(), k, r, res.rows[r].track_id);
        o += Fmt("<circle cx=\"%.2f\" cy=\"%.2f\" r=\"%.2f\" fill=\"%s\" stroke=\"none\"/>\n",
                 cv.X(res.worlds[k].trajectories[r][Tf - 1][0]), cv.Y(res.worlds[k].trajectories[r][Tf - 1][1]),
                 2.0 + 4.0 * p, color);
      }
      o += "</g>\n";
    }
  }
  o += "</g>\n";

  o += "<g id=\"ground-truth\" fill=\"none\" stroke=\"#111111\" stroke-width=\"2.5\" stroke-dasharray=\"7,4\">\n";
  for (const Row& row : rows) {
    const ScenarioTrack& tr = sc.tracks[static_cast<size_t>(row.track_index)];
    std::string pts;
    int n = 0;
    for (int i = 0; i < Tf; ++i) {
      const ScenarioState* s = tr.At(end_step + i);
      if (!s) break;
      cv.Point(&pts, s->x, s->y);
      ++n;
    }
    if (n >= 2) {
      o += Fmt("<polyline points=\"%s\"><title>ground truth of %s track %" PRId64 " (%d frames)</title></polyline>\n",
               pts.c_str(), row.role, row.id, n);
    }
  }
  o += "</g>\n";

  std::vector<std::pair<int64_t, const char*>> highlight;
  for (const Row& row : rows) highlight.push_back({row.id, "#111111"});
  SvgHistories(&o, cv, scene, highlight);

  const double y0 = cv.height();
  o += Fmt("<g id=\"caption\" font-family=\"sans-serif\" font-size=\"13\" fill=\"#222222\">\n"
           "<rect x=\"0\" y=\"%.2f\" width=\"%.2f\" height=\"70\" fill=\"#ffffff\" stroke=\"#dddddd\"/>\n",
           y0, cv.width());
  o += Fmt("<text x=\"10\" y=\"%.2f\">scenario %s (%s), t = %d s, multi-agent: %s, %d rows; one colour per world, "
           "dashed: ground truth</text>\n",
           y0 + 18, sc.scenario_id.c_str(), sc.city.c_str(), end_step / 10, StatusName(res.status), res.num_rows);
  std::string legend;
  for (int k = 0; ok && k < K; ++k) legend += Fmt("%sworld %d p %.3f", k ? "; " : "", k, res.worlds[k].probability);
  o += Fmt("<text x=\"10\" y=\"%.2f\">%s</text>\n", y0 + 36, legend.c_str());
  o += Fmt("<text x=\"10\" y=\"%.2f\" fill=\"#b00000\">weights from the blob given (random unless converted from the "
           "official checkpoint): random weights make the predictions meaningless</text>\n",
           y0 + 54);
  SvgScaleBar(&o, cv, y0);
  o += "</g>\n</svg>\n";
  return WriteTextFile(path, o, error);
}

template <class Cfg>
int Run(const ReplayOptions& opt, const Scenario& sc, const platform::AlignedFile& blob_file) {
  using Engine = sharp::engine::MultiAgentWorldEngine<Cfg>;
  using Result = sharp::engine::MultiAgentStepResult<Cfg>;
  constexpr int K = Engine::kK;
  static sharp::WeightBlob blob;
  static Engine engine;
  static sharp::model::PanelBuffer<Engine> panels;  // weights packed at Init into this buffer
  static sharp::scene::SceneInput scene;
  static Result result;

  Status st = sharp::LoadWeightBlob(blob_file.data(), blob_file.size(), Cfg::kModel, &blob);
  if (st == Status::kOk) st = engine.Init(blob, panels.panels());
  if (st != Status::kOk) {
    std::fprintf(stderr, "sharp_replay: %s: %s\n", opt.weights.c_str(), StatusName(st));
    return 1;
  }
  std::vector<Row> all = OfficialRows(sc);
  if (all.size() > static_cast<size_t>(kMaRows)) {
    std::printf("note: %zu rows, the replay keeps the first %d\n", all.size(), kMaRows);
    all.resize(kMaRows);
  }
  std::printf("rows (official order: focal, then scored by track-id string):");
  for (const Row& r : all) std::printf(" %s %" PRId64, r.role, r.id);
  std::printf(" (%zu rows, %d stream slots)\n", all.size(), Engine::kSlots);

  std::string error;
  if ((!opt.svg_dir.empty() && !MakeDir(opt.svg_dir, &error)) ||
      (!opt.dump_dir.empty() && !MakeDir(opt.dump_dir, &error))) {
    std::fprintf(stderr, "sharp_replay: %s\n", error.c_str());
    return 1;
  }
  const int last_time = opt.last_time_given ? opt.last_time : kMaDefaultLastTime;
  Hasher hash;
  sharp::metrics::MaMetricsSums sums;
  sharp::metrics::MaSceneMetrics last{};
  int last_t = 0;
  std::vector<double> step_ms;
  bool any_rejected = false;
  for (int t = 1; t <= last_time; ++t) {
    const int end_step = 10 * t;
    if (end_step >= sc.num_timesteps) break;
    if (!BuildWindow(sc, end_step, &scene, &error)) {
      std::fprintf(stderr, "sharp_replay: %s\n", error.c_str());
      return 1;
    }
    std::vector<Row> rows;
    for (const Row& r : all) {
      if (sc.tracks[static_cast<size_t>(r.track_index)].At(end_step - 1) != nullptr) {
        rows.push_back(r);
      } else {
        std::printf("  note: %s %" PRId64 " has no state at frame %d: not a row of this step\n", r.role, r.id,
                    end_step - 1);
      }
    }
    scene.num_targets = static_cast<int>(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) scene.target_ids[i] = rows[i].id;

    const uint64_t t0 = sharp::platform::MonotonicNanos();
    const Status s = engine.Step(scene, &result);
    const uint64_t t1 = sharp::platform::MonotonicNanos();
    const double ms = static_cast<double>(t1 - t0) * 1e-6;
    step_ms.push_back(ms);
    HashMaStep(result, &hash);
    std::printf("step t=%d s (frames %d-%d, %d tracks, %d lanes): %s, %d rows, %.1f ms\n", t, end_step - 10,
                end_step - 1, scene.num_tracks, scene.num_lanes, StatusName(s), result.num_rows, ms);
    for (int r = 0; r < result.num_rows; ++r) {
      const auto& row = result.rows[r];
      std::printf("  row %d %-6s %-8" PRId64 " %-24s", r, rows[static_cast<size_t>(r)].role, row.track_id,
                  StatusName(row.status));
      if (s == Status::kOk) {
        std::printf(" slot %d %s%s", row.slot, row.new_stream ? "new " : "cont", row.truncated ? " truncated" : "");
      }
      std::printf("\n");
    }
    if (s != Status::kOk) {
      std::printf("  refused (bad row %d): nothing predicted\n", result.bad_row);
      any_rejected = true;
    } else {
      sharp::metrics::MaSceneMetrics m;
      int h = 0;
      if (ComputeMaStepMetrics(result, sc, rows, end_step, &m, &h)) {
        sums.Add(m);
        last = m;
        last_t = t;
        std::printf("  MA metrics: H %3d | avgMinADE %7.3f avgMinFDE %7.3f actorMR %.3f (%d/%d) "
                    "avgBrierMinFDE %7.3f | best world %d\n",
                    h, m.avg_min_ade, m.avg_min_fde, m.actor_mr, m.missed, m.num_agents, m.avg_brier_min_fde,
                    m.best_world);
      } else {
        std::printf("  MA metrics: none (horizon %d)\n", h);
      }
      std::printf("  world p:");
      for (int k = 0; k < K; ++k) std::printf(" %.3f", result.worlds[k].probability);
      std::printf("\n");
    }
    char name[32];
    std::snprintf(name, sizeof name, "step_%02d", t);
    if (!opt.svg_dir.empty() &&
        !WriteMaSvg(opt.svg_dir + "/" + name + ".svg", sc, scene, end_step, rows, result, &error)) {
      std::fprintf(stderr, "sharp_replay: %s\n", error.c_str());
      return 1;
    }
    if (!opt.dump_dir.empty() && s == Status::kOk && !DumpStep(opt.dump_dir + "/" + name, result, &error)) {
      std::fprintf(stderr, "sharp_replay: %s\n", error.c_str());
      return 1;
    }
  }

  PrintStepTiming(step_ms, "MultiAgentWorldEngine::Step");
  if (sums.scenes > 0) {
    std::printf("last step t=%d s (the official evaluation): avgMinADE %.3f avgMinFDE %.3f actorMR %.3f "
                "avgBrierMinFDE %.3f\n",
                last_t, last.avg_min_ade, last.avg_min_fde, last.actor_mr, last.avg_brier_min_fde);
    std::printf("mean over %" PRId64 " steps: avgMinADE %.3f avgMinFDE %.3f actorMR %.3f avgBrierMinFDE %.3f\n",
                sums.scenes, sums.AvgMinAde(), sums.AvgMinFde(), sums.ActorMr(), sums.AvgBrierMinFde());
  }
  if (!opt.svg_dir.empty()) std::printf("svg: %zu files in %s\n", step_ms.size(), opt.svg_dir.c_str());
  return FinishReplay(opt, hash.h, any_rejected ? 1 : 0);
}

}  // namespace

int ReplayMultiAgent(const ReplayOptions& opt, const Scenario& sc, const platform::AlignedFile& blob_file,
                     bool biased) {
  return biased ? Run<MaReplayConfig<true>>(opt, sc, blob_file) : Run<MaReplayConfig<false>>(opt, sc, blob_file);
}

}  // namespace sharp::tools
