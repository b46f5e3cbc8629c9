// sharp_count_steps: Init, then a first step and N streaming steps of the
// single-agent engine on the full scene (64 agents / 256 lanes, 1 s apart,
// bench_common.h), and nothing else: no clock, no calibration loop, so the
// process executes a fixed instruction sequence for a counter wrapped around
// the whole of it (tests/bench/qemu_insn_count.c under qemu-user, valgrind on
// the host). Differences of two runs give the per-step counts:
//   first step     = count(BLOB 1 0) - count(BLOB 0 0)
//   streaming step = (count(BLOB 1 N) - count(BLOB 1 M)) / (N - M)
// (tests/bench/count_instructions.sh). An instruction count, not a time.
//
//   sharp_count_steps BLOB FIRST(0|1) N      (SHARP_KERNELS picks the kernel set)
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "bench_common.h"
#include "sharp_platform/kernel_env.h"

namespace {

using namespace sharp::bench;

constexpr int kCycle = 4;  // streaming steps cycle through these scenes

Model g_model;
sharp::model::PanelBuffer<Model> g_panels;  // weights packed at Init into this buffer
Input g_scenes[kCycle];
Output g_output;
sharp::WeightBlob g_blob;
sharp::platform::AlignedFile g_blob_file;

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: sharp_count_steps BLOB FIRST(0|1) STREAMING_STEPS\n");
    return 2;
  }
  if (!sharp::platform::UseKernelSetFromEnvironment()) {
    std::fprintf(stderr, "sharp_count_steps: SHARP_KERNELS=%s: not a kernel set this build and CPU run\n",
                 std::getenv("SHARP_KERNELS"));
    return 2;
  }
  const bool first = std::atoi(argv[2]) != 0;
  const int steps = std::atoi(argv[3]);
  if (LoadBenchBlob(argv[1], "sharp_count_steps", &g_blob_file, &g_blob).empty()) return 1;
  if (g_model.Init(g_blob, g_panels.panels()) != sharp::Status::kOk) {
    std::fprintf(stderr, "sharp_count_steps: Init failed\n");
    return 1;
  }
  // Scenes are made whatever the arguments, so that runs differ by steps only.
  for (int i = 0; i < kCycle; ++i) MakeScene(SceneKind::kFull, static_cast<uint64_t>(i) + 1, &g_scenes[i]);
  float t = 5.0f;
  float check = 0.0f;
  if (first) {
    g_scenes[0].timestamp = t;
    if (g_model.Step(0, g_scenes[0], &g_output) != sharp::Status::kOk) return 1;
    check += g_output.y_hat[0][59][0];
    for (int s = 0; s < steps; ++s) {
      Input& in = g_scenes[(s + 1) % kCycle];
      t += 1.0f;
      in.timestamp = t;
      if (g_model.Step(0, in, &g_output) != sharp::Status::kOk) return 1;
      check += g_output.y_hat[0][59][0];
    }
  }
  std::printf("{\"tool\": \"sharp_count_steps\", \"isa\": \"%s\", \"first\": %d, \"streaming_steps\": %d, "
              "\"check\": %.6f}\n",
              BuildIsa(), first ? 1 : 0, first ? steps : 0, static_cast<double>(check));
  return 0;
}
