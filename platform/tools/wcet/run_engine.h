// RunEngine<Cfg, Engine, Result>: one engine type's measurement. Loads the blob
// (and companion) for the engine's configuration, initialises the engine,
// runs the warm-up steps with the hook counting marks, reserves the record
// buffers from that count, then times every measured step (wall, thread CPU,
// cycles) with the hook recording every block. Nothing allocates between
// BeginMeasurement and EndMeasurement. Each engine_*.cpp instantiates it once.
#pragma once

#include <cstdlib>
#include <memory>
#include <string>

#include "environment.h"
#include "full_scene.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/blob/packed_weights.h"
#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_engine.h"
#include "sharp/model/weights.h"
#include "sharp/ops/kernel_set.h"
#include "sharp_platform/clock.h"

namespace sharp::wcet {

// Rows of a step whose status is not kOk.
template <class Cfg, int N>
int FailedRows(const engine::WorldStepResult<Cfg, N>& r) {
  int n = 0;
  for (int i = 0; i < r.num_targets; ++i) n += r.targets[i].status != Status::kOk ? 1 : 0;
  return n;
}
template <class Cfg>
int FailedRows(const engine::MultiAgentStepResult<Cfg>& r) {
  int n = 0;
  for (int i = 0; i < r.num_rows; ++i) n += r.rows[i].status != Status::kOk ? 1 : 0;
  return n;
}

// The engine's weights, in the form the options ask for; *error on failure.
struct Weights {
  WeightBlob blob;
  PackedWeights pack;
  std::unique_ptr<float, decltype(&std::free)> buffer{nullptr, &std::free};
  model::WeightPanels panels;

  bool Load(const Environment& env, const ModelConfig& config, size_t buffer_floats, std::string* error) {
    Status s = LoadWeightBlob(env.blob.data(), env.blob.size(), config, &blob);
    if (s != Status::kOk) return Fail("weights", s, error);
    if (blob.panel_form()) return true;  // the single file holds its panels: nothing else to give
    if (env.pack.size() > 0) {
      s = LoadPackedWeights(env.pack.data(), env.pack.size(), blob, &pack);
      if (s != Status::kOk) return Fail("pack", s, error);
      panels.companion = &pack;
      return true;
    }
    // No companion: packed once at Init into this buffer (what an ECU without one does).
    const size_t bytes = (buffer_floats * sizeof(float) + 63) / 64 * 64;
    buffer.reset(static_cast<float*>(std::aligned_alloc(64, bytes)));
    panels.buffer = buffer.get();
    panels.buffer_floats = buffer_floats;
    return buffer != nullptr || Fail("panel buffer", Status::kInvalidArgument, error);
  }
  static bool Fail(const char* what, Status s, std::string* error) {
    *error = std::string(what) + ": " + StatusName(s);
    return false;
  }
};

template <class Cfg>
std::string CapacityLine(int lane_points) {
  return std::to_string(Cfg::kMaxAgents) + " agents, " + std::to_string(Cfg::kMaxLanes) + " lanes per target, " +
         std::to_string(Cfg::kMaxStreams) + " streams, K " + std::to_string(Cfg::kNumModes) + ", T_f " +
         std::to_string(Cfg::kFutureSteps) + ", " + std::to_string(lane_points) + "-point lanes";
}

// The measured loop (after the warm-up): per sample the scene, the eviction
// in cold mode, then the step between the clocks.
template <class Engine, class Result>
void MeasureSteps(Environment& env, Engine* e, typename Engine::SceneInput* scene, Result* result,
                  const FullScene& gen, double t0, Measurement* m) {
  const Options& o = env.options;
  for (long i = 0; i < o.samples; ++i) {
    gen.Fill(t0 + static_cast<double>(i), o.targets, scene);
    if (o.cold) env.evictor.Evict();
    m->marks.SetSample(static_cast<int32_t>(i));
    const uint64_t c0 = env.cycles.Read(), cpu0 = ThreadCpuNanos(), w0 = platform::MonotonicNanos();
    const Status s = e->Step(*scene, result);
    const uint64_t w1 = platform::MonotonicNanos(), cpu1 = ThreadCpuNanos(), c1 = env.cycles.Read();
    m->marks.SetSample(-1);
    StepSample& out = m->steps[static_cast<size_t>(i)];
    out = StepSample{w1 - w0, cpu1 - cpu0, c1 - c0, s, FailedRows(*result)};
    m->failed_rows += out.failed_rows;
  }
}

template <class Cfg, class Engine, class Result>
int RunEngine(Environment& env, int lane_points, Measurement* m) {
  const Options& o = env.options;
  Weights w;
  if (!w.Load(env, Cfg::kModel, Engine::kPackedWeightFloats, &m->error)) return 1;
  m->panels = w.blob.panel_form() ? "single file" : w.panels.companion != nullptr ? "companion" : "buffer";
  std::unique_ptr<Engine> e(new Engine);  // megabytes: on the heap, before the measurement
  std::unique_ptr<typename Engine::SceneInput> scene(new typename Engine::SceneInput);
  std::unique_ptr<Result> result(new Result);
  scene->Clear();
  const Status init = e->Init(w.blob, w.panels);
  if (init != Status::kOk) {
    Weights::Fail("Init", init, &m->error);
    return 1;
  }
  m->kernel_set = ops::KernelSetName(ops::ActiveKernelSet());
  m->capacity = CapacityLine<Cfg>(lane_points);
  e->SetProfileFullTargetSets(o.full_target_sets);  // the worst geometry whatever the endpoints
  e->SetTimingHook(m->marks.Hook());  // counts only until Reserve and SetSample
  const FullScene gen(lane_points);
  double t = 10.0;
  // NOLINTNEXTLINE(cert-flp30-c): the induction variable is i; t is the scene time it carries
  for (long i = 0; i < o.warmup; ++i, t += 1.0) {
    gen.Fill(t, o.targets, scene.get());
    const size_t before = m->marks.counted();
    const Status s = e->Step(*scene, result.get());
    m->marks_per_step = static_cast<long>(m->marks.counted() - before);
    m->failed_warmup += (s != Status::kOk || FailedRows(*result) != 0) ? 1 : 0;
  }
  const size_t per_step = static_cast<size_t>(m->marks_per_step);
  if (!m->marks.Reserve(per_step * static_cast<size_t>(o.samples) + per_step)) {
    m->error = "no memory for " + std::to_string(o.samples) + " steps of " + std::to_string(per_step) +
               " marks: fewer --samples";
    return 1;
  }
  m->steps.assign(static_cast<size_t>(o.samples), StepSample{});
  env.BeginMeasurement();
  MeasureSteps(env, e.get(), scene.get(), result.get(), gen, t, m);
  env.EndMeasurement();
  return 0;
}

}  // namespace sharp::wcet
