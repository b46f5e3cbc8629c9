// sharp_replay: replays a sharp-scenario file through the world-frame step API.
//
//   sharp_replay SCENARIO_FILE --weights BLOB [--svg DIR] [--dump DIR]
//                [--golden FILE] [--last-time T] [--multi-agent] [--large-capacity]
//                [--quirks official|causal]
//
// A blob of the AV1 or nuScenes preset replays a scenario file of that
// dataset (version 2, docs/scenario_format.md) through WorldEngine of the
// preset: see sharp_replay_presets.cpp (--quirks, default official; no SVG,
// dump, --last-time, --multi-agent or --large-capacity there).
//
// --large-capacity runs an engine with more tokens per target than the
// default 64 agents / 256 lanes (replay_common.h LargeReplayConfig: 128 / 256
// unless built with other SHARP_REPLAY_LARGE_MAX_AGENTS / _LANES), so that no
// target of a dense scene is truncated (a row prints "truncated" when more
// agents or lanes passed the official rules than the engine holds).
//
// --multi-agent (with a multi-agent blob) replays through the multi-agent
// engine instead: see sharp_replay_ma.cpp. Without it, the single-agent
// replay below (a multi-agent blob is refused, and vice versa).
//
// Prediction times t = 1, 2, ... s (at most 10, and only while the scenario
// has a frame after the window): the window for time t covers frames
// 10t-10 .. 10t-1 (the official split point cur_step = 10t, time_s = 10t * 0.1),
// and its targets are the focal track and the scored tracks, in that order.
// One engine (sharp/engine/world_engine.h) runs every step, so each target is
// one stream over the whole replay. Per step the tool prints the step status,
// the wall time of WorldEngine::Step for all targets (platform clock, one
// thread), and per target its status and the metrics against the ground truth:
//
//   horizon H: the future frames 10t, 10t+1, ... for which the target has a
//     state, counted from frame 10t without a gap and capped at T_f = 100. A
//     scenario of 110 frames gives H = 100 at t = 1 and 110 - 10t after that:
//     as the official evaluation does (pl_modules.py truncates y_hat to the
//     ground-truth length), every metric uses the first H points of each
//     predicted trajectory, and the "final" point is point H-1, not T_f-1.
//   minADE_k / minFDE_k: over the k most probable modes (k = 1, 6), the
//     smallest mean / final Euclidean error (metres, world frame).
//   MR_k: 1 when the final error of all k most probable modes is > 2 m.
//   brier-minFDE6 (av2-api's definition): FDE of the mode with the smallest
//     final error + (1 - p)^2 of that mode's probability. (The official SHARP
//     repository's brier_minFDE instead takes the minimum over modes of
//     FDE + (1 - p)^2; the two agree when the best-endpoint mode also
//     minimises the sum.)
//
// --svg DIR writes DIR/step_<tt>.svg per step (SVG 1.1, self-contained): lanes,
// the observed histories of every track in the window, each target's K
// predictions (opacity and width by probability), its ground truth (dashed),
// and the focal target's predictions of the other agents (thin).
// --dump DIR writes the raw world-frame outputs per step and target:
// DIR/step_<tt>/<track id>_{trajectories [K,T_f,2] f8, probabilities [K] f4,
// frame [3] f8 (origin x, y, theta), others [n,T_f,2] f8, other_ids [n] i8}.npy
// and DIR/step_<tt>/status.txt ("<track id> <status>" per target).
//
// The last line is `hash: <16 hex digits>`: FNV-1a 64 over, for every step in
// order: time_s (f8), the step status (i32), num_targets (i32), and for every
// target row in order: track_id (i8), status (i32), and when the status is
// kOk: new_stream (u1), truncated (u1), trajectories (K*T_f*2 f8),
// probabilities (K f4), num_others (i32), other_track_ids (n i8), others
// (n*T_f*2 f8); native little-endian bytes. --golden FILE compares it with the
// first line of FILE that is not empty and does not start with '#'.
//
// Exit status: 0 success, 1 bad input (scenario, weights) or a rejected step,
// 2 bad usage, 3 hash differs from the golden.
#include <algorithm>
#include <array>
#include <cinttypes>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <type_traits>
#include <vector>

#include "common/npy.h"
#include "common/replay_common.h"
#include "common/scenario_file.h"
#include "common/tool_files.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "sharp_platform/clock.h"
#include "sharp_platform/file.h"
#include "sharp_platform/kernel_env.h"

namespace {

using sharp::Status;
using sharp::StatusName;
using namespace sharp::tools;

constexpr int kMaxTime = 10;        // prediction times 1 .. 10 s

using Options = ReplayOptions;
static_assert(kMaxTime == kReplayMaxTime, "one time range");

int Usage(const char* why) {
  if (why) std::fprintf(stderr, "sharp_replay: %s\n", why);
  std::fprintf(stderr,
               "usage: sharp_replay SCENARIO_FILE --weights BLOB [--svg DIR] [--dump DIR] [--golden FILE]\n"
               "                    [--last-time T] [--multi-agent] [--large-capacity] [--quirks official|causal]\n");
  return 2;
}

bool ParseArgs(int argc, char** argv, Options* o, std::string* why) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) {
        *why = "missing value after " + a;
        return false;
      }
      *out = argv[++i];
      return true;
    };
    if (a == "--help" || a == "-h") {
      o->help = true;
    } else if (a == "--multi-agent") {
      o->multi_agent = true;
    } else if (a == "--large-capacity") {
      o->large_capacity = true;
    } else if (a == "--quirks") {
      std::string v;
      if (!value(&v)) return false;
      if (v != "official" && v != "causal") {
        *why = "--quirks takes official or causal";
        return false;
      }
      o->causal_quirks = v == "causal";
      o->quirks_given = true;
    } else if (a == "--weights") {
      if (!value(&o->weights)) return false;
    } else if (a == "--svg") {
      if (!value(&o->svg_dir)) return false;
    } else if (a == "--dump") {
      if (!value(&o->dump_dir)) return false;
    } else if (a == "--golden") {
      if (!value(&o->golden)) return false;
    } else if (a == "--last-time") {
      std::string v;
      if (!value(&v)) return false;
      char* end = nullptr;
      const long t = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0' || t < 1 || t > kMaxTime) {
        *why = "--last-time takes an integer 1.." + std::to_string(kMaxTime);
        return false;
      }
      o->last_time = static_cast<int>(t);
      o->last_time_given = true;
    } else if (!a.empty() && a[0] == '-') {
      *why = "unknown option " + a;
      return false;
    } else if (o->scenario.empty()) {
      o->scenario = a;
    } else {
      *why = "more than one SCENARIO_FILE";
      return false;
    }
  }
  if (o->help) return true;
  if (o->scenario.empty()) {
    *why = "missing SCENARIO_FILE";
    return false;
  }
  if (o->weights.empty()) {
    *why = "missing --weights BLOB";
    return false;
  }
  return true;
}

// ------------------------------------------------------------------ metrics
// (targets, metrics and hash: common/replay_common.h, shared with sharp_eval)
struct Sums {
  int n = 0;
  double ade1 = 0, fde1 = 0, ade6 = 0, fde6 = 0, brier6 = 0, mr1 = 0, mr6 = 0;
  void Add(const TargetMetrics& m) {
    ++n;
    ade1 += m.ade1;
    fde1 += m.fde1;
    ade6 += m.ade6;
    fde6 += m.fde6;
    brier6 += m.brier6;
    mr1 += m.mr1;
    mr6 += m.mr6;
  }
};

// ------------------------------------------------------------------ dump
NpyArray MakeArray(NpyDtype dtype, const std::vector<int64_t>& shape, const void* values) {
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
  using R = typename std::remove_reference<decltype(res.targets[0])>::type;
  constexpr int K = R::kK, Tf = R::kTf;
  if (!sharp::tools::MakeDir(dir, error)) return false;
  std::ofstream st(dir + "/status.txt");
  for (int t = 0; t < res.num_targets; ++t) {
    const R& r = res.targets[t];
    st << r.track_id << " " << StatusName(r.status) << "\n";
    if (r.status != Status::kOk) continue;
    const std::string p = dir + "/" + std::to_string(r.track_id) + "_";
    const double frame[3] = {r.origin[0], r.origin[1], r.theta};
    const int64_t n = r.num_others;
    if (!WriteNpy(p + "trajectories.npy", MakeArray(NpyDtype::kFloat64, {K, Tf, 2}, r.trajectories), error) ||
        !WriteNpy(p + "probabilities.npy", MakeArray(NpyDtype::kFloat32, {K}, r.probabilities), error) ||
        !WriteNpy(p + "frame.npy", MakeArray(NpyDtype::kFloat64, {3}, frame), error) ||
        !WriteNpy(p + "others.npy", MakeArray(NpyDtype::kFloat64, {n, Tf, 2}, r.others), error) ||
        !WriteNpy(p + "other_ids.npy", MakeArray(NpyDtype::kInt64, {n}, r.other_track_ids), error)) {
      return false;
    }
  }
  if (!st) {
    *error = dir + "/status.txt: write error";
    return false;
  }
  return true;
}

// ------------------------------------------------------------------ SVG
// The prediction itself: the most probable mode's world position 1, 3, 6 and
// 10 s ahead, and all K probabilities (a line after the target's status line).
template <class R>
void PrintPrediction(const R& r) {
  int best = 0;
  for (int k = 1; k < R::kK; ++k) {
    if (r.probabilities[k] > r.probabilities[best]) best = k;
  }
  std::printf("         mode %d (p %.3f):", best, r.probabilities[best]);
  for (int step : {9, 29, 59, R::kTf - 1}) {
    if (step < R::kTf) {
      std::printf(" +%.0fs (%.2f, %.2f)", (step + 1) * 0.1, r.trajectories[best][step][0], r.trajectories[best][step][1]);
    }
  }
  std::printf(" | p:");
  for (int k = 0; k < R::kK; ++k) std::printf(" %.3f", r.probabilities[k]);
  std::printf("\n");
}

template <class Result>
bool WriteSvg(const std::string& path, const Scenario& sc, const sharp::scene::SceneInput& scene, int end_step,
              const std::vector<TargetInfo>& targets, const Result& res, std::string* error) {
  using R = typename std::remove_reference<decltype(res.targets[0])>::type;
  constexpr int K = R::kK, Tf = R::kTf, T = sharp::scene::kHistoryFrames;
  // View: the targets' histories, ground truth and predictions (within 150 m of
  // the target), plus a margin, squared; at least 80 m across.
  Box box;
  for (size_t t = 0; t < targets.size(); ++t) {
    const ScenarioTrack& tr = sc.tracks[static_cast<size_t>(targets[t].track_index)];
    for (int f = end_step - T; f < end_step + Tf; ++f) {
      const ScenarioState* s = tr.At(f);
      if (s) box.Add(s->x, s->y);
    }
    const R& r = res.targets[t];
    if (r.status != Status::kOk) continue;
    for (int k = 0; k < K; ++k) {
      for (int i = 0; i < Tf; ++i) {
        const double dx = r.trajectories[k][i][0] - r.origin[0], dy = r.trajectories[k][i][1] - r.origin[1];
        if (dx * dx + dy * dy < 150.0 * 150.0) box.Add(r.trajectories[k][i][0], r.trajectories[k][i][1]);
      }
    }
  }
  const SvgCanvas cv = MakeCanvas(box, sc);

  std::string o;
  SvgOpen(&o, cv, 70.0,
          Fmt("SHARP replay: scenario %s, t = %d s (observed frames %d-%d)", sc.scenario_id.c_str(), end_step / 10,
              end_step - T, end_step - 1));
  SvgLanes(&o, cv, sc);

  // The focal target's auxiliary predictions of the other agents.
  o += "<g id=\"others\" fill=\"none\" stroke=\"#9467bd\" stroke-width=\"1\" stroke-opacity=\"0.45\">\n";
  if (!targets.empty() && res.num_targets > 0 && res.targets[0].status == Status::kOk) {
    const R& r = res.targets[0];
    for (int j = 0; j < r.num_others; ++j) {
      std::string pts;
      for (int i = 0; i < Tf; ++i) cv.Point(&pts, r.others[j][i][0], r.others[j][i][1]);
      o += Fmt("<polyline points=\"%s\"><title>y_hat_others: track %" PRId64 "</title></polyline>\n", pts.c_str(),
               r.other_track_ids[j]);
    }
  }
  o += "</g>\n";

  o += "<g id=\"predictions\" fill=\"none\" stroke-linecap=\"round\" stroke-linejoin=\"round\">\n";
  for (size_t t = 0; t < targets.size() && static_cast<int>(t) < res.num_targets; ++t) {
    const R& r = res.targets[t];
    if (r.status != Status::kOk) continue;
    const char* color = kTargetColors[t % 6];
    float pmax = 0.0f;
    for (int k = 0; k < K; ++k) pmax = std::max(pmax, r.probabilities[k]);
    o += Fmt("<g id=\"prediction-%" PRId64 "\" stroke=\"%s\">\n", r.track_id, color);
    for (int k = 0; k < K; ++k) {
      const double p = r.probabilities[k];
      const double rel = pmax > 0.0f ? p / pmax : 0.0;
      std::string pts;
      for (int i = 0; i < Tf; ++i) cv.Point(&pts, r.trajectories[k][i][0], r.trajectories[k][i][1]);
      o += Fmt("<polyline points=\"%s\" stroke-opacity=\"%.3f\" stroke-width=\"%.2f\"><title>%s track %" PRId64
               ", mode %d, p = %.3f</title></polyline>\n",
               pts.c_str(), 0.15 + 0.85 * rel, 1.0 + 4.0 * p, targets[t].role, r.track_id, k, p);
      o += Fmt("<circle cx=\"%.2f\" cy=\"%.2f\" r=\"%.2f\" fill=\"%s\" fill-opacity=\"%.3f\" stroke=\"none\"/>\n",
               cv.X(r.trajectories[k][Tf - 1][0]), cv.Y(r.trajectories[k][Tf - 1][1]), 2.0 + 4.0 * p, color,
               0.15 + 0.85 * rel);
    }
    o += "</g>\n";
  }
  o += "</g>\n";

  o += "<g id=\"ground-truth\" fill=\"none\" stroke=\"#111111\" stroke-width=\"2.5\" stroke-dasharray=\"7,4\">\n";
  for (size_t t = 0; t < targets.size(); ++t) {
    const ScenarioTrack& tr = sc.tracks[static_cast<size_t>(targets[t].track_index)];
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
               pts.c_str(), targets[t].role, targets[t].id, n);
    }
  }
  o += "</g>\n";

  std::vector<std::pair<int64_t, const char*>> highlight;
  for (size_t t = 0; t < targets.size(); ++t) highlight.push_back({targets[t].id, kTargetColors[t % 6]});
  SvgHistories(&o, cv, scene, highlight);

  // Caption, legend, scale bar.
  const double y0 = cv.height();
  o += Fmt("<g id=\"caption\" font-family=\"sans-serif\" font-size=\"13\" fill=\"#222222\">\n"
           "<rect x=\"0\" y=\"%.2f\" width=\"%.2f\" height=\"70\" fill=\"#ffffff\" stroke=\"#dddddd\"/>\n",
           y0, cv.width());
  o += Fmt("<text x=\"10\" y=\"%.2f\">scenario %s (%s), prediction time t = %d s: observed frames %d-%d, "
           "predicted 0.1-10 s ahead</text>\n",
           y0 + 18, sc.scenario_id.c_str(), sc.city.c_str(), end_step / 10, end_step - T, end_step - 1);
  std::string legend;
  for (size_t t = 0; t < targets.size() && static_cast<int>(t) < res.num_targets; ++t) {
    legend += Fmt("%s%s %" PRId64 " [%s] ", t ? "; " : "", targets[t].role, targets[t].id,
                  StatusName(res.targets[t].status));
  }
  o += Fmt("<text x=\"10\" y=\"%.2f\">targets: %s- dashed: ground truth, thin purple: focal y_hat_others</text>\n",
           y0 + 36, legend.c_str());
  o += Fmt("<text x=\"10\" y=\"%.2f\" fill=\"#b00000\">weights from the blob given (random unless converted from the "
           "official checkpoint): random weights make the predictions meaningless</text>\n",
           y0 + 54);
  SvgScaleBar(&o, cv, y0);
  o += "</g>\n</svg>\n";
  return WriteTextFile(path, o, error);
}

// ------------------------------------------------------------------ replay
template <class Cfg>
int Replay(const Options& opt, const Scenario& sc, const sharp::platform::AlignedFile& blob_file) {
  using Engine = sharp::engine::WorldEngine<Cfg>;
  using Result = sharp::engine::WorldStepResult<Cfg>;
  // Large: static storage, one set per configuration.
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

  const std::vector<TargetInfo> targets = ReplayTargets(sc);
  std::printf("targets:");
  for (const auto& t : targets) std::printf(" %s %" PRId64, t.role, t.id);
  std::printf(" (%zu, %d stream slots)\n", targets.size(), Engine::kSlots);

  std::string error;
  if ((!opt.svg_dir.empty() && !sharp::tools::MakeDir(opt.svg_dir, &error)) ||
      (!opt.dump_dir.empty() && !sharp::tools::MakeDir(opt.dump_dir, &error))) {
    std::fprintf(stderr, "sharp_replay: %s\n", error.c_str());
    return 1;
  }

  Hasher hash;
  Sums sums;
  std::vector<double> step_ms;
  bool any_rejected = false;
  const int tf = Cfg::kFutureSteps;
  for (int t = 1; t <= opt.last_time; ++t) {
    const int end_step = 10 * t;
    if (end_step >= sc.num_timesteps) break;  // no frame left to predict
    if (!BuildWindow(sc, end_step, &scene, &error)) {
      std::fprintf(stderr, "sharp_replay: %s\n", error.c_str());
      return 1;
    }
    scene.num_targets = static_cast<int>(targets.size());
    for (size_t i = 0; i < targets.size(); ++i) scene.target_ids[i] = targets[i].id;

    const uint64_t t0 = sharp::platform::MonotonicNanos();
    const Status s = engine.Step(scene, &result);
    const uint64_t t1 = sharp::platform::MonotonicNanos();
    const double ms = static_cast<double>(t1 - t0) * 1e-6;
    step_ms.push_back(ms);
    HashStep(result, &hash);
    std::printf("step t=%d s (frames %d-%d, %d tracks, %d lanes): %s, %d targets, %.1f ms\n", t, end_step - 10,
                end_step - 1, scene.num_tracks, scene.num_lanes, StatusName(s), result.num_targets, ms);
    if (s != Status::kOk) {
      any_rejected = true;
      continue;
    }
    for (int i = 0; i < result.num_targets; ++i) {
      const auto& r = result.targets[i];
      const ScenarioTrack& tr = sc.tracks[static_cast<size_t>(targets[static_cast<size_t>(i)].track_index)];
      std::printf("  %-6s %-8" PRId64 " %-24s", targets[static_cast<size_t>(i)].role, r.track_id, StatusName(r.status));
      if (r.status != Status::kOk) {
        std::printf(" (not predicted)\n");
        continue;
      }
      std::printf(" slot %d %s%s", r.slot, r.new_stream ? "new " : "cont", r.truncated ? " truncated" : "");
      const TargetMetrics m = ComputeTargetMetrics(r, GroundTruth(tr, end_step, tf));
      if (m.horizon == 0) {
        std::printf(" | no ground truth\n");
        PrintPrediction(r);
        continue;
      }
      sums.Add(m);
      std::printf(" | H %3d | minADE1 %7.3f minFDE1 %7.3f minADE6 %7.3f minFDE6 %7.3f MR1 %d MR6 %d "
                  "brier-minFDE6 %7.3f\n",
                  m.horizon, m.ade1, m.fde1, m.ade6, m.fde6, m.mr1, m.mr6, m.brier6);
      PrintPrediction(r);
    }
    char name[32];
    std::snprintf(name, sizeof name, "step_%02d", t);
    if (!opt.svg_dir.empty() &&
        !WriteSvg(opt.svg_dir + "/" + name + ".svg", sc, scene, end_step, targets, result, &error)) {
      std::fprintf(stderr, "sharp_replay: %s\n", error.c_str());
      return 1;
    }
    if (!opt.dump_dir.empty() && !DumpStep(opt.dump_dir + "/" + name, result, &error)) {
      std::fprintf(stderr, "sharp_replay: %s\n", error.c_str());
      return 1;
    }
  }

  PrintStepTiming(step_ms, Fmt("%zu targets each, WorldEngine::Step", targets.size()));
  if (sums.n > 0) {
    const double n = sums.n;
    std::printf("mean over %d predictions: minADE1 %.3f minFDE1 %.3f minADE6 %.3f minFDE6 %.3f MR1 %.3f MR6 %.3f "
                "brier-minFDE6 %.3f\n",
                sums.n, sums.ade1 / n, sums.fde1 / n, sums.ade6 / n, sums.fde6 / n, sums.mr1 / n, sums.mr6 / n,
                sums.brier6 / n);
  }
  if (!opt.svg_dir.empty()) std::printf("svg: %zu files in %s\n", step_ms.size(), opt.svg_dir.c_str());
  return FinishReplay(opt, hash.h, any_rejected ? 1 : 0);
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  std::string why;
  if (!ParseArgs(argc, argv, &opt, &why)) return Usage(why.c_str());
  if (opt.multi_agent && opt.large_capacity) return Usage("--large-capacity is single-agent only");
  if (!sharp::platform::UseKernelSetFromEnvironment()) {
    std::fprintf(stderr, "sharp_replay: SHARP_KERNELS=%s: not a kernel set this build and CPU run\n",
                 std::getenv("SHARP_KERNELS"));
    return 1;
  }
  if (opt.help) {
    Usage(nullptr);
    return 0;
  }
  Scenario sc;
  if (!ReadScenarioFile(opt.scenario, &sc, &why)) {
    std::fprintf(stderr, "sharp_replay: %s\n", why.c_str());
    return 1;
  }
  sharp::platform::AlignedFile blob_file;
  if (!sharp::platform::ReadFileAligned(opt.weights.c_str(), &blob_file)) {
    std::fprintf(stderr, "sharp_replay: %s: cannot read\n", opt.weights.c_str());
    return 1;
  }
  sharp::tools::BlobFlags flags;
  if (!sharp::tools::ReadBlobFlags(blob_file, &flags, &why)) {
    std::fprintf(stderr, "sharp_replay: %s: %s\n", opt.weights.c_str(), why.c_str());
    return 1;
  }
  const bool biased = flags.biased_interaction;
  std::printf("scenario %s (%s): %zu tracks, %zu lanes, %d timesteps of %g s\n", sc.scenario_id.c_str(),
              sc.city.c_str(), sc.tracks.size(), sc.lanes.size(), sc.num_timesteps, sc.timestep_s);
  std::printf("weights %s (producer \"%s\", biased_interaction %d, multi_agent %d)\n", opt.weights.c_str(),
              flags.producer.c_str(), biased ? 1 : 0, flags.multi_agent ? 1 : 0);
  std::printf("NOTE: this project ships no trained weights. Unless this blob was converted from the official SHARP "
              "checkpoint (docs/converting_checkpoints.md), its weights are RANDOM: the predictions and metrics "
              "below are meaningless; the pipeline (import, preprocessing, model, streams, world frame) is the "
              "real one.\n");
  if (flags.preset != "av2" || sc.dataset != ScenarioDataset::kAv2) {
    if (opt.multi_agent || opt.large_capacity || opt.last_time_given || !opt.svg_dir.empty() ||
        !opt.dump_dir.empty()) {
      return Usage("--multi-agent, --large-capacity, --last-time, --svg and --dump are AV2 only");
    }
    return ReplayPreset(opt, sc, blob_file, flags.preset, biased);
  }
  if (opt.quirks_given) return Usage("--quirks applies to the AV1 and nuScenes presets");
  if (opt.multi_agent != flags.multi_agent) {
    std::fprintf(stderr, "sharp_replay: %s is a %s blob; %s\n", opt.weights.c_str(),
                 flags.multi_agent ? "multi-agent" : "single-agent",
                 flags.multi_agent ? "replay it with --multi-agent" : "--multi-agent needs a multi-agent blob");
    return 1;
  }
  if (opt.multi_agent) return ReplayMultiAgent(opt, sc, blob_file, biased);
  if (opt.large_capacity) {
    std::printf("capacity: %d agents, %d lanes per target (--large-capacity)\n", LargeReplayConfig<true>::kMaxAgents,
                LargeReplayConfig<true>::kMaxLanes);
    return biased ? Replay<LargeReplayConfig<true>>(opt, sc, blob_file)
                  : Replay<LargeReplayConfig<false>>(opt, sc, blob_file);
  }
  return biased ? Replay<ReplayConfig<true>>(opt, sc, blob_file) : Replay<ReplayConfig<false>>(opt, sc, blob_file);
}
