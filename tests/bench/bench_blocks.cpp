// Google Benchmark: the engine's blocks and whole steps for B targets.
//
//   sharp_bench_blocks [--sharp_blob=PATH] [Google Benchmark flags]
//
// B targets = B focal agents, each its own stream with its own scene (same
// token counts, different values: sharp::bench::MakeScene with seed b).
// A "step for B targets" is SharpModel::StepMany of the B streams where the
// engine has that batch API (and B > 1), else B calls of Step; a block for B
// targets is the block's Forward over the B targets' inputs one after another
// (block-major order: the block's weights stay in cache).
//
// Benchmarks (name / scene / threads / B):
//   BM_Step/{first,streaming}/scene/threads_T/B   whole steps (first: no memory;
//                                                 streaming: memory, target-centric, relay)
//   BM_Block/<block>/scene/threads_T/B            one block, called directly
//     (sharp::model::<Block>::Forward with the inputs a traced step recorded;
//      no StepTrace on the timed path)
// threads_2 exists where the engine has a worker pool and model::Exec
// (detected at compile time): steps get a 2-worker TaskRunner
// (SetTaskRunner), blocks an Exec of 2 workers.
// Scenes: full (64 agents / 256 lanes), typical (40 / 180), worst (64 / 256
// packed within 28 m, endpoints forced onto the focal agent: every target set
// holds all 320 tokens; only for the blocks and steps whose work depends on
// the sets). Counters:
//   targets, agents, lanes           sizes
//   mflop_per_target                 analytic GEMM MFLOP of one target (flop_model.h)
//   gflops_wall, gflops_cpu          achieved GFLOP/s over wall / this thread's CPU time
//   ms_per_target_wall/_cpu          per-target time
//   target_set                       mean members per mode (streaming)
// Wall and CPU are measured around the timed calls only (the machine may be
// shared: CPU time excludes time the thread was descheduled).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <type_traits>
#include <string>
#include <vector>

#include "bench_common.h"
#include "flop_model.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/model/agent_encoder.h"
#include "sharp/model/auxiliary_predictor.h"
#include "sharp/model/context_streamer.h"
#include "sharp/model/lane_encoder.h"
#include "sharp/model/multimodal_decoder.h"
#include "sharp/model/positional_embedding.h"
#include "sharp/model/scene_encoder.h"
#include "sharp/model/scene_tokens.h"
#include "sharp/model/target_centric_encoder.h"
#include "sharp/model/trajectory_relay.h"
#include "sharp/model/weights.h"
#include "sharp/ops/gemm.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"

// The engine's execution context and worker pool, where it has them (PerfA:
// blocks take a model::Exec; sharp_platform::WorkerPool): then every block
// and step is also registered with 2 threads, and B > 1 steps use StepMany.
// Without them the blocks take a GemmScratch* and everything runs on 1 thread.
#if defined(__has_include)
#if __has_include("sharp/model/exec.h") && __has_include("sharp_platform/worker_pool.h")
#include "sharp/model/exec.h"
#include "sharp/parallel.h"
#include "sharp_platform/worker_pool.h"
#define SHARP_BENCH_EXEC 1
#endif
#endif

namespace {

using namespace sharp::bench;
namespace model = sharp::model;

#ifdef SHARP_BENCH_EXEC
constexpr int kMaxThreads = Model::kMaxWorkers;
#else
constexpr int kMaxThreads = 1;
#endif

constexpr int kD = Cfg::kEmbedDim;
constexpr int kS = Cfg::kMaxTokens;
constexpr int kK = Cfg::kNumModes;
constexpr int kTf = Cfg::kFutureSteps;
constexpr int kA = Cfg::kMaxAgents;

Model g_model;
sharp::model::PanelBuffer<Model> g_panels;  // packed at Init into this buffer
Output g_output;
Trace g_trace;
sharp::WeightBlob g_blob;
sharp::platform::AlignedFile g_blob_file;
model::SharpWeights g_w;
alignas(64) float g_arena[Model::kArenaFloats];
sharp::ops::GemmScratch g_gemm[kMaxThreads];
Output g_outputs[kMaxTargets];
#ifdef SHARP_BENCH_EXEC
sharp::platform::WorkerPool g_pool;
sharp::TaskRunnerFor<sharp::platform::WorkerPool> g_runner(&g_pool);
bool g_pool_ok = false;

#endif

// What a block's Forward takes last: an Exec (workers + per-worker GEMM
// scratch) or, for the blocks that stay serial, a GemmScratch*; one argument
// converts to either, so this file follows the engine's block signatures.
struct ExecArg {
#ifdef SHARP_BENCH_EXEC
  model::Exec e;
  operator const model::Exec&() const { return e; }
  operator sharp::ops::GemmScratch*() const { return e.gemm; }
#else
  sharp::ops::GemmScratch* g;
  operator sharp::ops::GemmScratch*() const { return g; }
#endif
};

ExecArg MakeExec(int threads) {
  ExecArg a;
#ifdef SHARP_BENCH_EXEC
  if (threads > 1 && g_pool_ok) {
    a.e.runner = &g_runner;
    a.e.workers = threads;
  }
  a.e.gemm = g_gemm;
#else
  (void)threads;
  a.g = g_gemm;
#endif
  return a;
}
#define SHARP_BENCH_EXEC_ARG(threads) MakeExec(threads)

// The model's weights are packed at Init where the engine packs them
// (PackSharpWeights); the blocks called directly get the same packed panels.
template <class M, class W>
auto PackLikeTheEngine(W* w, int) -> decltype(M::kPackedWeightFloats, PackSharpWeights(w, (float*)nullptr, size_t{0}),
                                              bool()) {
  static float* storage =
      static_cast<float*>(std::aligned_alloc(64, (M::kPackedWeightFloats * sizeof(float) + 63) / 64 * 64));
  PackSharpWeights(w, storage, M::kPackedWeightFloats);
  return true;
}
template <class M, class W>
bool PackLikeTheEngine(W*, long) {
  return false;
}

// Threads and API of the step benchmarks: the model's task runner and StepMany where available.
template <class M, class = void>
struct HasStepMany : std::false_type {};
template <class M>
struct HasStepMany<M, std::void_t<typename M::StepRequest>> : std::true_type {};

void UseThreads(int threads) {
#ifdef SHARP_BENCH_EXEC
  g_model.SetTaskRunner(threads > 1 && g_pool_ok ? &g_runner : nullptr);
#else
  (void)threads;
#endif
}

// Steps of streams [0, B) on inputs[]: StepMany when available and B > 1, else Step per stream.
template <class M>
bool StepAll(M* model, const Input* inputs, int B) {
  if constexpr (HasStepMany<M>::value) {
    if (B > 1) {
      typename M::StepRequest req[kMaxTargets];
      for (int b = 0; b < B; ++b) {
        req[b].stream = b;
        req[b].input = &inputs[b];
        req[b].output = &g_outputs[b];
      }
      return model->StepMany(req, B) == sharp::Status::kOk;
    }
  }
  bool ok = true;
  for (int b = 0; b < B; ++b) ok = model->Step(b, inputs[b], &g_outputs[b]) == sharp::Status::kOk && ok;
  return ok;
}
model::TargetSets<Cfg> g_sets_out;
alignas(64) float g_x[kS][kD];
float g_modes[kK][kD];
float g_y_hat[kK][2 * kTf];
float g_pi[kK];
float g_others[kA][2 * kTf];

// What one target's blocks read, recorded from two traced steps (first, then
// streaming 1 s later with the same scene). All tokens are key-valid, so the
// compact axis equals the official token axis of the trace.
struct TargetData {
  Input input;
  model::SceneTokens<Cfg> tok;
  alignas(64) float x[kS][kD];          // tokens + pos_embed (streamer input, both steps)
  alignas(64) float streamed0[kS][kD];  // scene-encoder input
  alignas(64) float scene0[kS][kD];     // decoder input, first step
  alignas(64) float scene1[kS][kD];     // decoder input, streaming step
  sharp::StreamState<Cfg> memory;       // state after the first step
  float pose[4];
  float previous[kK][2 * kTf];
  model::TargetSets<Cfg> sets;          // target sets of the streaming step
  float modes1[kK][kD];                 // decoder output of the streaming step (relay input)
  float y_hat1[kK][2 * kTf];
  StepCounts first, streaming;
};

struct SceneCache {
  std::vector<std::unique_ptr<TargetData>> targets;
};
SceneCache g_cache[3];

bool g_ready = false;

void Compact(const float (*official)[kD], int n, float (*out)[kD]) {
  std::memcpy(out, official, sizeof(float) * static_cast<size_t>(n) * kD);
}

// Records target `b` of `kind` (stream 0 of the model is used as a scratch stream).
std::unique_ptr<TargetData> Prepare(SceneKind kind, int b) {
  auto t = std::make_unique<TargetData>();
  MakeScene(kind, static_cast<uint64_t>(b), &t->input);
  const int na = t->input.num_agents, nl = t->input.num_lanes, n = na + nl;
  g_model.ResetStream(0);
  if (g_model.Step(0, t->input, &g_output, &g_trace) != sharp::Status::kOk) return nullptr;
  t->first = CountsFromTrace(g_trace, 0, 0);
  // Tokens as Run builds them (every token valid: compact index == input row order).
  t->tok.num_agents = na;
  t->tok.num_lanes = nl;
  for (int i = 0; i < n; ++i) {
    const bool agent = i < na;
    const int r = agent ? i : i - na;
    t->tok.row[i] = static_cast<int16_t>(r);
    t->tok.source[i] = static_cast<int16_t>(i);
    t->tok.center[i][0] = agent ? t->input.x_centers[r][0] : t->input.lane_centers[r][0];
    t->tok.center[i][1] = agent ? t->input.x_centers[r][1] : t->input.lane_centers[r][1];
    t->tok.angle[i] = agent ? t->input.x_angles[r][Cfg::kHistorySteps - 1] : t->input.lane_angles[r];
    t->tok.id[i] = agent ? static_cast<float>(t->input.agent_ids[r]) : t->input.lane_ids[r];
    std::memcpy(t->tok.embed[i], g_trace.tokens[i], sizeof(float) * kD);
    for (int c = 0; c < kD; ++c) t->x[i][c] = g_trace.tokens[i][c] + g_trace.pos_embed[i][c];
  }
  Compact(g_trace.streamed, n, t->streamed0);
  Compact(g_trace.scene_encoded, n, t->scene0);
  std::memcpy(static_cast<void*>(&t->memory), g_model.stream_state(0), sizeof(t->memory));
  if (kind == SceneKind::kWorst) ForceEndpointsAtFocal(&g_model, 0);
  t->input.timestamp += 1.0f;
  if (g_model.Step(0, t->input, &g_output, &g_trace) != sharp::Status::kOk) return nullptr;
  t->input.timestamp -= 1.0f;
  t->streaming = CountsFromTrace(g_trace, na, nl);
  Compact(g_trace.scene_encoded, n, t->scene1);
  std::memcpy(t->pose, g_trace.memory_pose, sizeof t->pose);
  std::memcpy(t->previous, g_trace.previous_y_hat, sizeof t->previous);
  std::memcpy(t->modes1, g_trace.decoder_modes, sizeof t->modes1);
  std::memcpy(t->y_hat1, g_trace.y_hat_decoder, sizeof t->y_hat1);
  model::TargetCentricEncoder<Cfg>::Forward(g_w, t->tok, &t->previous[0][0], &t->sets,
                                            model::Scratch(g_arena, Model::kArenaFloats), SHARP_BENCH_EXEC_ARG(1));
  return t;
}

// The first `count` targets of `kind`, prepared once.
bool EnsureTargets(SceneKind kind, int count) {
  auto& v = g_cache[static_cast<int>(kind)].targets;
  while (static_cast<int>(v.size()) < count) {
    auto t = Prepare(kind, static_cast<int>(v.size()));
    if (!t) return false;
    v.push_back(std::move(t));
  }
  return true;
}

TargetData& Target(SceneKind kind, int b) { return *g_cache[static_cast<int>(kind)].targets[b]; }

enum class Block {
  kAgentEncoder,
  kLaneEncoder,
  kPosEmbed,
  kStreamerFirst,
  kStreamerStreaming,
  kSceneEncoder,
  kTargetCentric,
  kDecoderFirst,
  kDecoderStreaming,
  kAuxiliary,
  kRelay,
};

double BlockFlops(Block b, const TargetData& t) {
  const StepFlops f0 = CountStepFlops(t.first), f1 = CountStepFlops(t.streaming);
  switch (b) {
    case Block::kAgentEncoder: return f0.agent_encoder;
    case Block::kLaneEncoder: return f0.lane_encoder;
    case Block::kPosEmbed: return f0.pos_embed;
    case Block::kStreamerFirst: return f0.streamer;
    case Block::kStreamerStreaming: return f1.streamer;
    case Block::kSceneEncoder: return f0.scene_encoder;
    case Block::kTargetCentric: return f1.target_centric;
    case Block::kDecoderFirst: return f0.decoder;
    case Block::kDecoderStreaming: return f1.decoder;
    case Block::kAuxiliary: return f0.auxiliary;
    case Block::kRelay: return f1.relay;
  }
  return 0.0;
}

// One call of the block for target t on `threads` workers.
void RunBlock(Block b, TargetData& t, int threads) {
  const model::Scratch arena(g_arena, Model::kArenaFloats);
  const auto ex = SHARP_BENCH_EXEC_ARG(threads);
  const int na = t.tok.num_agents, nl = t.tok.num_lanes, n = na + nl;
  switch (b) {
    case Block::kAgentEncoder:
      model::AgentEncoder<Cfg>::Forward(g_w, t.input, t.tok.row, na, &g_x[0][0], arena, ex);
      break;
    case Block::kLaneEncoder:
      model::LaneEncoder<Cfg>::Forward(g_w, t.input, t.tok.row + na, nl, &g_x[na][0], arena, ex);
      break;
    case Block::kPosEmbed:
      model::PositionalEmbedding<Cfg>::Forward(g_w.pos_embed, t.tok.center, t.tok.angle, n, &g_x[0][0], arena,
                                               ex);
      break;
    case Block::kStreamerFirst:
    case Block::kStreamerStreaming: {
      std::memcpy(g_x, t.x, sizeof(float) * static_cast<size_t>(n) * kD);  // in place: fresh input
      model::StreamerMemory mem;
      const float zero[4] = {0, 0, 0, 0};
      if (b == Block::kStreamerStreaming) {
        mem.tokens = &t.memory.x_encoder[0][0];
        mem.ids = t.memory.ids;
        mem.count = t.memory.num_tokens;
        mem.num_agents = t.memory.num_agents;
      }
      model::ContextStreamer<Cfg>::Forward(g_w, &g_x[0][0], t.tok.id, na, nl, mem,
                                           b == Block::kStreamerStreaming ? t.pose : zero, arena, ex);
      break;
    }
    case Block::kSceneEncoder:
      std::memcpy(g_x, t.streamed0, sizeof(float) * static_cast<size_t>(n) * kD);
      model::SceneEncoder<Cfg>::Forward(g_w, &g_x[0][0], n, arena, ex);
      break;
    case Block::kTargetCentric:
      model::TargetCentricEncoder<Cfg>::Forward(g_w, t.tok, &t.previous[0][0], &g_sets_out, arena, ex);
      break;
    case Block::kDecoderFirst:
      model::MultimodalDecoder<Cfg>::Forward(g_w, &t.scene0[0][0], n, nullptr, &g_modes[0][0], &g_y_hat[0][0], g_pi,
                                             arena, ex);
      break;
    case Block::kDecoderStreaming:
      model::MultimodalDecoder<Cfg>::Forward(g_w, &t.scene1[0][0], n, &t.sets, &g_modes[0][0], &g_y_hat[0][0], g_pi,
                                             arena, ex);
      break;
    case Block::kAuxiliary:
      model::AuxiliaryPredictor<Cfg>::Forward(g_w, &t.scene0[1][0], na - 1, &g_others[0][0], arena, ex);
      break;
    case Block::kRelay:
      std::memcpy(g_modes, t.modes1, sizeof g_modes);
      std::memcpy(g_y_hat, t.y_hat1, sizeof g_y_hat);
      model::TrajectoryRelay<Cfg>::Forward(g_w, &g_modes[0][0], &g_y_hat[0][0], &t.memory.x_mode[0][0],
                                           &t.previous[0][0], t.pose, arena, ex);
      break;
  }
  benchmark::ClobberMemory();
}

void SetRateCounters(benchmark::State& state, double flops_per_target, int targets, uint64_t wall_ns,
                     uint64_t cpu_ns) {
  const double iters = static_cast<double>(state.iterations());
  const double total = flops_per_target * targets * iters;
  state.counters["targets"] = targets;
  state.counters["mflop_per_target"] = flops_per_target * 1e-6;
  if (wall_ns > 0) state.counters["gflops_wall"] = total / static_cast<double>(wall_ns);
  if (cpu_ns > 0) state.counters["gflops_cpu"] = total / static_cast<double>(cpu_ns);
  if (iters > 0) {
    state.counters["ms_per_target_wall"] = static_cast<double>(wall_ns) * 1e-6 / (iters * targets);
    state.counters["ms_per_target_cpu"] = static_cast<double>(cpu_ns) * 1e-6 / (iters * targets);
  }
}

void BM_Block(benchmark::State& state, Block block, SceneKind kind, int threads) {
  const int B = static_cast<int>(state.range(0));
  if (!g_ready || !EnsureTargets(kind, B)) {
    state.SkipWithError("setup failed");
    return;
  }
  uint64_t wall = 0, cpu = 0;
  for (auto _ : state) {
    const uint64_t w0 = WallNanos(), c0 = ThreadCpuNanos();
    for (int b = 0; b < B; ++b) RunBlock(block, Target(kind, b), threads);
    cpu += ThreadCpuNanos() - c0;
    wall += WallNanos() - w0;
  }
  double flops = 0.0;
  for (int b = 0; b < B; ++b) flops += BlockFlops(block, Target(kind, b));
  SetRateCounters(state, flops / B, B, wall, cpu);
  state.counters["threads"] = threads;
  state.counters["agents"] = SceneAgents(kind);
  state.counters["lanes"] = SceneLanes(kind);
  if (block == Block::kTargetCentric || block == Block::kDecoderStreaming) {
    double sum = 0;
    for (int k = 0; k < kK; ++k) sum += Target(kind, 0).streaming.target_count[k];
    state.counters["target_set"] = sum / kK;
  }
}

// Whole steps of B streams (StepMany where the engine has it and B > 1, else
// Step per stream). Streaming: every iteration advances all B streams by 1 s;
// every 50 iterations the streams restart (outside the timing).
void BM_Step(benchmark::State& state, bool streaming, SceneKind kind, int threads) {
  const int B = static_cast<int>(state.range(0));
  if (!g_ready || !EnsureTargets(kind, B)) {
    state.SkipWithError("setup failed");
    return;
  }
  static Input inputs[kMaxTargets];
  for (int b = 0; b < B; ++b) inputs[b] = Target(kind, b).input;
  UseThreads(threads);
  bool ok = true;
  auto restart = [&]() {
    for (int b = 0; b < B; ++b) {
      g_model.ResetStream(b);
      inputs[b].timestamp = Target(kind, b).input.timestamp;
    }
    if (streaming) ok = StepAll(&g_model, inputs, B) && ok;
  };
  restart();
  int since = 0;
  uint64_t wall = 0, cpu = 0;
  for (auto _ : state) {
    if (!streaming || ++since > 50) {
      state.PauseTiming();
      restart();
      since = 1;
      state.ResumeTiming();
    }
    const uint64_t w0 = WallNanos(), c0 = ThreadCpuNanos();
    if (streaming) {
      for (int b = 0; b < B; ++b) {
        inputs[b].timestamp += 1.0f;
        if (kind == SceneKind::kWorst) ForceEndpointsAtFocal(&g_model, b);
      }
    }
    ok = StepAll(&g_model, inputs, B) && ok;
    cpu += ThreadCpuNanos() - c0;
    wall += WallNanos() - w0;
    benchmark::DoNotOptimize(g_outputs[0].y_hat[0][0][0]);
  }
  UseThreads(1);
  if (!ok) {
    state.SkipWithError("Step failed");
    return;
  }
  double flops = 0.0;
  for (int b = 0; b < B; ++b) {
    const TargetData& t = Target(kind, b);
    flops += CountStepFlops(streaming ? t.streaming : t.first).total();
  }
  SetRateCounters(state, flops / B, B, wall, cpu);
  state.counters["threads"] = threads;
  state.counters["agents"] = SceneAgents(kind);
  state.counters["lanes"] = SceneLanes(kind);
  state.SetLabel(HasStepMany<Model>::value && B > 1 ? "StepMany" : "Step");
  if (streaming) {
    double sum = 0;
    for (int k = 0; k < kK; ++k) sum += Target(kind, 0).streaming.target_count[k];
    state.counters["target_set"] = sum / kK;
  }
}

const int kTargets[] = {1, 8, 16, 32, 64};

void Register() {
  const SceneKind kinds[] = {SceneKind::kFull, SceneKind::kTypical, SceneKind::kWorst};
  struct BlockName {
    Block b;
    const char* name;
    bool set_dependent;
  };
  const BlockName blocks[] = {
      {Block::kAgentEncoder, "agent_encoder", false},   {Block::kLaneEncoder, "lane_encoder", false},
      {Block::kPosEmbed, "pos_embed", false},           {Block::kStreamerFirst, "streamer_first", false},
      {Block::kStreamerStreaming, "streamer_streaming", false}, {Block::kSceneEncoder, "scene_encoder", false},
      {Block::kTargetCentric, "target_centric", true},  {Block::kDecoderFirst, "decoder_first", false},
      {Block::kDecoderStreaming, "decoder_streaming", true}, {Block::kAuxiliary, "auxiliary", false},
      {Block::kRelay, "relay", false},
  };
  std::vector<int> thread_counts = {1};
#ifdef SHARP_BENCH_EXEC
  if (g_pool_ok) thread_counts.push_back(2);
#endif
  for (int threads : thread_counts) {
    const std::string tt = "/threads_" + std::to_string(threads);
    for (bool streaming : {false, true}) {
      for (SceneKind k : kinds) {
        if (k == SceneKind::kWorst && !streaming) continue;  // a first step has no target sets: = full
        const std::string name =
            std::string("BM_Step/") + (streaming ? "streaming/" : "first/") + SceneName(k) + tt;
        auto* bm = benchmark::RegisterBenchmark(name.c_str(), BM_Step, streaming, k, threads);
        for (int B : kTargets) bm->Arg(B);
        bm->ArgName("B")->Unit(benchmark::kMillisecond)->UseRealTime()->Repetitions(3)->ReportAggregatesOnly(true);
      }
    }
    for (const BlockName& bl : blocks) {
      for (SceneKind k : kinds) {
        if (k == SceneKind::kWorst && !bl.set_dependent) continue;  // same work as full
        const std::string name = std::string("BM_Block/") + bl.name + "/" + SceneName(k) + tt;
        auto* bm = benchmark::RegisterBenchmark(name.c_str(), BM_Block, bl.b, k, threads);
        for (int B : kTargets) bm->Arg(B);
        bm->ArgName("B")->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.2)->Repetitions(3)->ReportAggregatesOnly(
            true);
      }
    }
  }
}

bool Setup(const std::string& flag) {
  const std::string path = LoadBenchBlob(flag, "sharp_bench_blocks", &g_blob_file, &g_blob);
  if (path.empty()) return false;
  sharp::Status s = g_model.Init(g_blob, g_panels.panels());
  model::WeightDims dims{kD, Cfg::kMlpHidden, kK, kTf, Cfg::kActorTypes, Cfg::kHistFeatures, Cfg::kPoseFeatures,
                         Cfg::kBiasedInteraction, Cfg::kEncoderDepth, Cfg::kDecoderDepth, Cfg::kTargetDepth,
                         Cfg::kInteractionDepth};
  if (s == sharp::Status::kOk) s = model::ResolveSharpWeights(g_blob, dims, &g_w);
  if (s != sharp::Status::kOk) {
    std::fprintf(stderr, "sharp_bench_blocks: %s: %s\n", path.c_str(), sharp::StatusName(s));
    return false;
  }
  const bool packed = PackLikeTheEngine<Model>(&g_w, 0);
#ifdef SHARP_BENCH_EXEC
  g_pool_ok = kMaxThreads >= 2 && g_pool.Init(2);
#endif
  std::fprintf(stderr, "sharp_bench_blocks: weights %s%s; threads 1%s\n", path.c_str(),
               packed ? " (packed like the engine's Init)" : "", kMaxThreads >= 2 ? " and 2" : " only");
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::string blob_flag;
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    const char* kFlag = "--sharp_blob=";
    if (std::strncmp(argv[i], kFlag, std::strlen(kFlag)) == 0) {
      blob_flag = argv[i] + std::strlen(kFlag);
    } else {
      args.push_back(argv[i]);
    }
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  if (benchmark::ReportUnrecognizedArguments(n, args.data())) return 2;
  if (!Setup(blob_flag)) return 1;
  g_ready = true;
  Register();
  benchmark::AddCustomContext("engine", "SharpModel<Av2EngineConfig<64,256,true,64>>, random weights");
  benchmark::AddCustomContext("isa", BuildIsa());
  benchmark::AddCustomContext("flop_model", "GEMM + attention products, 2 FLOP per multiply-add (flop_model.h)");
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
