// The single-agent part of sharp_tensor_replay (examples/sharp_tensor_replay.cpp):
// Replay<Cfg> runs each batch row of the step directories as its own stream
// of a SharpModel<Cfg>. A header so that each preset's instantiation compiles
// in its own translation unit (sharp_tensor_replay_presets.cpp). Tool code.
#pragma once

#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "common/batch_io.h"
#include "common/npy.h"
#include "common/tool_files.h"
#include "common/trace_dump.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/model/model_io.h"
#include "sharp/model/sharp_model.h"
#include "sharp/model/step_trace.h"
#include "sharp/status.h"
#include "sharp_platform/clock.h"
#include "sharp_platform/file.h"

namespace sharp::tools::tensor_replay {

using sharp::Status;
using sharp::StatusName;

struct Options {
  std::string weights;
  std::string out;
  bool dump_blocks = false;
  bool multi_agent = false;
  bool large = false;  // AV2 only: the 128-agent / 512-lane engine
  int threads = 1;
  int repeat = 1;
  bool help = false;
  std::vector<std::string> steps;
};

inline int Fail(const std::string& what) {
  std::fprintf(stderr, "sharp_tensor_replay: error: %s\n", what.c_str());
  return 1;
}

// Runs the stream on SharpModel<Cfg>; the process exit status.
template <class Cfg>
int Replay(const Options& opt, const sharp::platform::AlignedFile& blob_file) {
  using Engine = sharp::SharpModel<Cfg>;
  constexpr int K = Cfg::kNumModes;
  constexpr int Tf = Cfg::kFutureSteps;
  // The engine, its input and output are large: static storage, one set per configuration.
  static Engine engine;
  static sharp::model::PanelBuffer<Engine> panels;  // weights packed at Init into this buffer
  static sharp::ModelInput<Cfg> input;
  static sharp::ModelOutput<Cfg> output;
  static sharp::WeightBlob blob;
  static sharp::StepTrace<Cfg> trace;

  Status st = sharp::LoadWeightBlob(blob_file.data(), blob_file.size(), Cfg::kModel, &blob);
  if (!sharp::Ok(st)) return Fail(opt.weights + ": weight blob rejected: " + StatusName(st));
  st = engine.Init(blob, panels.panels());
  if (!sharp::Ok(st)) return Fail(std::string("engine Init failed: ") + StatusName(st));

  // Read and validate every step before running any.
  std::vector<StepBatch> steps(opt.steps.size());
  for (size_t i = 0; i < opt.steps.size(); ++i) {
    std::string error;
    if (!ReadStepBatch(opt.steps[i], LimitsOf<Cfg>(), &steps[i], &error)) return Fail(error);
    if (steps[i].B > Cfg::kMaxStreams) {
      return Fail(opt.steps[i] + ": batch of " + std::to_string(steps[i].B) + " rows exceeds the engine's " +
                  std::to_string(Cfg::kMaxStreams) + " streams");
    }
    if (steps[i].B != steps[0].B) {
      return Fail(opt.steps[i] + ": batch of " + std::to_string(steps[i].B) + " rows, but " + opt.steps[0] +
                  " has " + std::to_string(steps[0].B) + " (each row is one stream)");
    }
  }
  std::string error;
  if (!sharp::tools::MakeDir(opt.out, &error)) return Fail(error);
  for (int b = 0; b < steps[0].B; ++b) engine.ResetStream(b);
  int failures = 0;
  for (size_t i = 0; i < steps.size(); ++i) {
    const StepBatch& s = steps[i];
    const int B = s.B, N = s.N;
    std::vector<float> y_hat(static_cast<size_t>(B) * K * Tf * 2, 0.0f);
    std::vector<float> pi(static_cast<size_t>(B) * K, 0.0f);
    std::vector<float> others(static_cast<size_t>(B) * (N - 1) * Tf * 2, 0.0f);
    std::string statuses;
    const std::string step_dir = opt.out + "/step_" + std::to_string(i);
    if (!sharp::tools::MakeDir(step_dir, &error)) return Fail(error);
    uint64_t nanos = 0;
    for (int b = 0; b < B; ++b) {
      FillModelInput<Cfg>(s, b, &input);
      const uint64_t t0 = sharp::platform::MonotonicNanos();
      st = engine.Step(b, input, &output, opt.dump_blocks ? &trace : nullptr);
      nanos += sharp::platform::MonotonicNanos() - t0;
      statuses += std::string(b ? "," : "") + StatusName(st);
      if (!sharp::Ok(st)) {
        ++failures;
        continue;
      }
      std::memcpy(&y_hat[static_cast<size_t>(b) * K * Tf * 2], output.y_hat, sizeof(float) * K * Tf * 2);
      std::memcpy(&pi[static_cast<size_t>(b) * K], output.pi, sizeof(float) * K);
      if (N > 1) {
        std::memcpy(&others[static_cast<size_t>(b) * (N - 1) * Tf * 2], output.y_hat_others,
                    sizeof(float) * (N - 1) * Tf * 2);
      }
      if (opt.dump_blocks) {
        const std::string row_dir = step_dir + "/blocks/row_" + std::to_string(b);
        if (!sharp::tools::MakeDir(row_dir, &error)) return Fail(error);
        if (!DumpStepTrace<Cfg>(trace, row_dir, &error)) return Fail(error);
      }
    }
    const NpyArray a_y = MakeFloat32Array({B, K, Tf, 2}, y_hat.data());
    const NpyArray a_pi = MakeFloat32Array({B, K}, pi.data());
    const NpyArray a_o = MakeFloat32Array({B, N - 1, Tf, 2}, others.data());
    if (!WriteNpy(step_dir + "/y_hat.npy", a_y, &error) || !WriteNpy(step_dir + "/pi.npy", a_pi, &error) ||
        !WriteNpy(step_dir + "/y_hat_others.npy", a_o, &error)) {
      return Fail(error);
    }
    uint64_t h = Fnv1a64(a_y.data.data(), a_y.data.size());
    h = Fnv1a64(a_pi.data.data(), a_pi.data.size(), h);
    h = Fnv1a64(a_o.data.data(), a_o.data.size(), h);
    std::printf("step %zu: %s B=%d N=%d M=%d status %s fnv1a64 %016" PRIx64 " time %.3f ms\n", i,
                opt.steps[i].c_str(), B, N, s.M, statuses.c_str(), h, static_cast<double>(nanos) * 1e-6);
    std::fflush(stdout);
  }
  if (failures) return Fail(std::to_string(failures) + " row-step(s) failed (see the statuses above)");
  return 0;
}



// The preset instantiations (sharp_tensor_replay_presets.cpp): the blob's
// preset and bias pick one. Each returns the exit status.
int ReplayAv2(const Options& opt, const sharp::platform::AlignedFile& blob, bool biased, bool large);
int ReplayAv1(const Options& opt, const sharp::platform::AlignedFile& blob, bool biased);
int ReplayNuscenes(const Options& opt, const sharp::platform::AlignedFile& blob, bool biased);
int ReplayCustom(const Options& opt, const sharp::platform::AlignedFile& blob, bool biased);

}  // namespace sharp::tools::tensor_replay
