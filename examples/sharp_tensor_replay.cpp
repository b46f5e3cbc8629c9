// sharp_tensor_replay: runs the C++ engine over recorded batch tensors.
//
//   sharp_tensor_replay --weights BLOB --out DIR [--dump-blocks] STEP_DIR...
//
// Each STEP_DIR holds one streaming step's batch as .npy files named by the
// official batch keys (x_positions_diff.npy, ..., timestamp.npy), with a leading
// batch dimension B >= 1 padded like the official collate_fn. Batch row b is
// stream b of the engine; the steps run in the order given. For step i the tool
// writes DIR/step_<i>/y_hat.npy [B,K,T_f,2], pi.npy [B,K] (logits) and
// y_hat_others.npy [B,N-1,T_f,2] (float32; padding agents are zero), and prints
// one line per step with the statuses and the FNV-1a 64 hash of those three
// arrays' bytes (in that order). --dump-blocks also writes the engine's
// per-block trace of every row to DIR/step_<i>/blocks/row_<b>/<name>.npy.
//
// --multi-agent (an MA blob): each STEP_DIR is ONE scene of R rows (row 0 the
// reference agent), the official MA batch keys with a leading R axis plus
// bs_indices.npy (all 0). Row r uses stream r unless the step directory has
// row_streams.npy (int64 [R]: the stream of each row, distinct); streams listed
// in reset_streams.npy (int64 [n], optional) are reset before the step (an
// agent that left, or one that joins as a new row). Outputs per step:
// y_hat.npy (R,K,T_f,4) and pi.npy (R,K): the rows' single-agent outputs;
// world_y_hat.npy (K,R,T_f,2), world_pi.npy (K,) logits and world_x_mode.npy
// (K,R,D): the consistency module's; the printed hash covers y_hat, pi,
// world_y_hat and world_pi. --dump-blocks writes the consistency module's
// per-block trace to DIR/step_<i>/blocks/consistency/<name>.npy.
// Timing (MA only): --threads N runs the rows on a worker pool of N (1 or 2)
// threads; --repeat N replays the whole stream N times (every stream reset at
// the start of each pass; outputs of the first pass) and prints each step's
// median time over the passes.
//
// The engine configuration (preset: av2, av1, nus or the custom size set the
// tool was built with; biased or unbiased interaction) is read from the blob;
// --large replays AV2 batches of up to 128 agents and 512 lanes per row
// (default 64 / 256), for scenes the default truncates. Exit status: 0 success, 1 bad input or engine failure (with a
// message), 2 bad usage.
#include <algorithm>
#include <cinttypes>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "common/batch_io.h"
#include "common/npy.h"
#include "common/tensor_replay.h"
#include "common/tool_files.h"
#include "common/trace_dump.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/engine_config.h"
#include "sharp/model/model_io.h"
#include "sharp/model/multi_agent_model.h"
#include "sharp/model/sharp_model.h"
#include "sharp/model/step_trace.h"
#include "sharp/status.h"
#include "sharp_platform/clock.h"
#include "sharp_platform/file.h"
#include "sharp_platform/worker_pool.h"


namespace {

using sharp::Status;
using sharp::StatusName;
using namespace sharp::tools;
using namespace sharp::tools::tensor_replay;

// Multi-agent: 8 rows per scene, 16 streams (rows may join and leave).
template <bool Biased>
using MaReplayConfig = sharp::Av2MaEngineConfig<64, 256, 8, Biased, 16>;

int Usage(const char* why) {
  if (why) std::fprintf(stderr, "sharp_tensor_replay: %s\n", why);
  std::fprintf(stderr,
               "usage: sharp_tensor_replay [--multi-agent] --weights BLOB --out DIR [--dump-blocks] STEP_DIR...\n"
               "  Runs each batch row as its own stream over the step directories (official batch\n"
               "  tensors as .npy files) and writes DIR/step_<i>/{y_hat,pi,y_hat_others}.npy.\n"
               "  --multi-agent: each step is one scene of rows (MA blob); writes\n"
               "  DIR/step_<i>/{y_hat,pi,world_y_hat,world_pi,world_x_mode}.npy.\n"
               "  --threads N (1|2), --repeat N: MA timing (median per step over N passes).\n"
               "  --large: AV2 engine of 128 agents / 512 lanes per row (default 64 / 256).\n"
               "  The engine follows the blob's preset: av2, av1, nus, or custom (the size set the\n"
               "  tool was built for: SHARP_REPLAY_CUSTOM_MODEL, docs/presets.md).\n");
  return 2;
}

bool ParseArgs(int argc, char** argv, Options* o, const char** why) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--weights" || a == "--out") {
      if (i + 1 >= argc) {
        *why = a == "--weights" ? "--weights needs a file" : "--out needs a directory";
        return false;
      }
      (a == "--weights" ? o->weights : o->out) = argv[++i];
    } else if (a == "--dump-blocks") {
      o->dump_blocks = true;
    } else if (a == "--multi-agent") {
      o->multi_agent = true;
    } else if (a == "--large") {
      o->large = true;
    } else if (a == "--threads" || a == "--repeat") {
      if (i + 1 >= argc) {
        *why = "--threads/--repeat need a number";
        return false;
      }
      const int v = std::atoi(argv[++i]);
      if (v < 1 || (a == "--threads" && v > 2) || v > 1000) {
        *why = "--threads must be 1 or 2, --repeat 1..1000";
        return false;
      }
      (a == "--threads" ? o->threads : o->repeat) = v;
    } else if (a == "-h" || a == "--help") {
      o->help = true;
      return true;
    } else if (a.size() > 1 && a[0] == '-' && a != "--") {
      static std::string msg;
      msg = "unknown option " + a;
      *why = msg.c_str();
      return false;
    } else if (a == "--") {
      for (++i; i < argc; ++i) o->steps.push_back(argv[i]);
    } else {
      o->steps.push_back(a);
    }
  }
  if (o->weights.empty()) {
    *why = "missing --weights BLOB";
    return false;
  }
  if (o->out.empty()) {
    *why = "missing --out DIR";
    return false;
  }
  if (o->steps.empty()) {
    *why = "no STEP_DIR given";
    return false;
  }
  return true;
}

// Optional int64 vector file; false (with *error) when present but malformed.
bool ReadOptionalInts(const std::string& path, std::vector<int64_t>* out, std::string* error) {
  out->clear();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return true;
  NpyArray a;
  if (!ReadNpy(path, &a, error)) return false;
  if (a.rank() != 1) {
    *error = path + ": expected a 1-D integer array, got shape " + a.ShapeString();
    return false;
  }
  return ToInt64(a, out, error);
}

// [K][kR][inner] rows [0, R) -> dense [K][R][inner].
template <int kR>
std::vector<float> WorldRows(const float* p, int K, int R, int inner) {
  std::vector<float> v(static_cast<size_t>(K) * R * inner);
  for (int k = 0; k < K; ++k) {
    std::memcpy(&v[static_cast<size_t>(k) * R * inner], p + static_cast<size_t>(k) * kR * inner,
                sizeof(float) * R * inner);
  }
  return v;
}

template <class Cfg>
bool DumpConsistencyTrace(const sharp::ConsistencyTrace<Cfg>& t, const std::string& dir, std::string* error) {
  constexpr int D = Cfg::kEmbedDim, K = Cfg::kNumModes, Tf = Cfg::kFutureSteps, kR = Cfg::kMaxRows;
  const int R = t.num_rows;
  auto put = [&](const char* name, const NpyArray& a) { return WriteNpy(dir + "/" + name + ".npy", a, error); };
  NpyArray types;
  types.dtype = NpyDtype::kInt64;
  types.shape = {R};
  types.data.resize(sizeof(int64_t) * R);
  NpyArray standing;
  standing.dtype = NpyDtype::kBool;
  standing.shape = {R};
  standing.data.resize(R);
  for (int r = 0; r < R; ++r) {
    const int64_t v = t.type_index[r];
    std::memcpy(types.data.data() + sizeof(int64_t) * r, &v, sizeof v);
    standing.data[r] = t.standing[r] ? 1 : 0;
  }
  NpyArray count;
  count.dtype = NpyDtype::kInt64;
  count.shape = {};
  const int64_t c = t.pooled_count;
  count.data.resize(sizeof c);
  std::memcpy(count.data.data(), &c, sizeof c);
  bool ok = put("pos_embed", MakeFloat32Array({R, D}, &t.pos_embed[0][0])) && put("type_index", types) &&
            put("tokens", MakeFloat32Array({R, K, D}, &t.tokens[0][0][0]));
  for (int i = 0; ok && i < sharp::ConsistencyTrace<Cfg>::kBlocks; ++i) {
    const std::string b1 = "blocks1_" + std::to_string(i), b2 = "blocks2_" + std::to_string(i);
    ok = put(b1.c_str(), MakeFloat32Array({R, K, D}, &t.blocks1[i][0][0][0])) &&
         put(b2.c_str(), MakeFloat32Array({K, R, D}, WorldRows<kR>(&t.blocks2[i][0][0][0], K, R, D).data()));
  }
  return ok && put("x_mode", MakeFloat32Array({K, R, D}, WorldRows<kR>(&t.x_mode[0][0][0], K, R, D).data())) &&
         put("y_hat", MakeFloat32Array({K, R, Tf, 2}, WorldRows<kR>(&t.y_hat[0][0][0][0], K, R, Tf * 2).data())) &&
         put("standing", standing) && put("pooled_count", count) &&
         put("pooled", MakeFloat32Array({K, D}, &t.pooled[0][0])) && put("pi", MakeFloat32Array({K}, t.pi));
}

template <class Cfg>
int ReplayMultiAgent(const Options& opt, const sharp::platform::AlignedFile& blob_file) {
  using Engine = sharp::MultiAgentModel<Cfg>;
  constexpr int K = Cfg::kNumModes, Tf = Cfg::kFutureSteps, D = Cfg::kEmbedDim, kR = Cfg::kMaxRows;
  static Engine engine;
  static sharp::model::PanelBuffer<Engine> panels;  // weights packed at Init into this buffer
  static sharp::ModelInput<Cfg> inputs[kR];
  static sharp::MultiAgentOutput<Cfg> output;
  static sharp::ConsistencyTrace<Cfg> trace;
  static sharp::WeightBlob blob;

  Status st = sharp::LoadWeightBlob(blob_file.data(), blob_file.size(), Cfg::kModel, &blob);
  if (!sharp::Ok(st)) return Fail(opt.weights + ": weight blob rejected: " + StatusName(st));
  st = engine.Init(blob, panels.panels());
  if (!sharp::Ok(st)) return Fail(std::string("engine Init failed: ") + StatusName(st));

  // Read and validate every step before running any.
  const size_t n = opt.steps.size();
  std::vector<StepBatch> steps(n);
  std::vector<std::vector<int64_t>> row_streams(n), resets(n);
  for (size_t i = 0; i < n; ++i) {
    std::string error;
    const std::string& dir = opt.steps[i];
    if (!ReadStepBatch(dir, LimitsOf<Cfg>(), &steps[i], &error)) return Fail(error);
    const int R = steps[i].B;
    if (R > kR) {
      return Fail(dir + ": " + std::to_string(R) + " rows exceed the engine's " + std::to_string(kR));
    }
    std::vector<int64_t> scenes;
    if (!ReadOptionalInts(dir + "/bs_indices.npy", &scenes, &error)) return Fail(error);
    for (int64_t b : scenes) {
      if (b != 0) return Fail(dir + "/bs_indices.npy: more than one scene (the engine runs one scene per step)");
    }
    if (!scenes.empty() && static_cast<int>(scenes.size()) != R) return Fail(dir + "/bs_indices.npy: not one per row");
    if (!ReadOptionalInts(dir + "/row_streams.npy", &row_streams[i], &error)) return Fail(error);
    if (row_streams[i].empty()) {
      for (int r = 0; r < R; ++r) row_streams[i].push_back(r);
    }
    if (static_cast<int>(row_streams[i].size()) != R) return Fail(dir + "/row_streams.npy: not one per row");
    if (!ReadOptionalInts(dir + "/reset_streams.npy", &resets[i], &error)) return Fail(error);
    for (int64_t q : row_streams[i]) {
      if (q < 0 || q >= Cfg::kMaxStreams) return Fail(dir + "/row_streams.npy: stream out of range");
    }
  }
  std::string error;
  if (!sharp::tools::MakeDir(opt.out, &error)) return Fail(error);
  static sharp::platform::WorkerPool pool;
  static sharp::TaskRunnerFor<sharp::platform::WorkerPool> runner(&pool);
  if (opt.threads > 1) {
    if (!pool.Init(opt.threads)) return Fail("cannot start the worker threads");
    engine.SetTaskRunner(&runner);
  }
  // Timing passes (every pass from reset streams); the outputs come from the first.
  std::vector<std::vector<double>> times(n);
  auto run_step = [&](size_t i, bool traced) {
    const StepBatch& s = steps[i];
    const int R = s.B;
    for (int64_t q : resets[i]) engine.ResetStream(static_cast<int>(q));
    int streams[kR];
    const sharp::ModelInput<Cfg>* rows[kR];
    for (int r = 0; r < R; ++r) {
      FillModelInput<Cfg>(s, r, &inputs[r]);
      streams[r] = static_cast<int>(row_streams[i][r]);
      rows[r] = &inputs[r];
    }
    const uint64_t t0 = sharp::platform::MonotonicNanos();
    const Status status = engine.Step(streams, rows, R, &output, traced ? &trace : nullptr);
    times[i].push_back(static_cast<double>(sharp::platform::MonotonicNanos() - t0) * 1e-6);
    return status;
  };
  for (int pass = 1; pass < opt.repeat; ++pass) {
    for (int q = 0; q < Cfg::kMaxStreams; ++q) engine.ResetStream(q);
    for (size_t i = 0; i < n; ++i) {
      if (!sharp::Ok(run_step(i, false))) break;  // reported by the pass below
    }
  }
  for (int q = 0; q < Cfg::kMaxStreams; ++q) engine.ResetStream(q);
  for (size_t i = 0; i < n; ++i) {
    const StepBatch& s = steps[i];
    const int R = s.B;
    const std::string step_dir = opt.out + "/step_" + std::to_string(i);
    if (!sharp::tools::MakeDir(step_dir, &error)) return Fail(error);
    st = run_step(i, true);
    if (!sharp::Ok(st)) {
      return Fail(opt.steps[i] + ": step refused: " + StatusName(st) + " (row " + std::to_string(engine.bad_row()) +
                  ")");
    }
    int streams[kR];
    for (int r = 0; r < R; ++r) streams[r] = static_cast<int>(row_streams[i][r]);
    std::vector<double> sorted = times[i];
    std::sort(sorted.begin(), sorted.end());
    const double median_ms = sorted[sorted.size() / 2];
    std::vector<float> y_hat(static_cast<size_t>(R) * K * Tf * 4, 0.0f), pi(static_cast<size_t>(R) * K);
    for (int r = 0; r < R; ++r) {
      for (int k = 0; k < K; ++k) {
        for (int t = 0; t < Tf; ++t) {
          float* o = &y_hat[((static_cast<size_t>(r) * K + k) * Tf + t) * 4];
          o[0] = output.y_hat[r][k][t][0];
          o[1] = output.y_hat[r][k][t][1];
        }
        pi[static_cast<size_t>(r) * K + k] = output.pi[r][k];
      }
    }
    const NpyArray a_y = MakeFloat32Array({R, K, Tf, 4}, y_hat.data());
    const NpyArray a_pi = MakeFloat32Array({R, K}, pi.data());
    const NpyArray a_wy = MakeFloat32Array({K, R, Tf, 2}, WorldRows<kR>(&output.world_y_hat[0][0][0][0], K, R, Tf * 2).data());
    const NpyArray a_wp = MakeFloat32Array({K}, output.world_pi);
    const NpyArray a_wx = MakeFloat32Array({K, R, D}, WorldRows<kR>(&trace.x_mode[0][0][0], K, R, D).data());
    if (!WriteNpy(step_dir + "/y_hat.npy", a_y, &error) || !WriteNpy(step_dir + "/pi.npy", a_pi, &error) ||
        !WriteNpy(step_dir + "/world_y_hat.npy", a_wy, &error) ||
        !WriteNpy(step_dir + "/world_pi.npy", a_wp, &error) ||
        !WriteNpy(step_dir + "/world_x_mode.npy", a_wx, &error)) {
      return Fail(error);
    }
    if (opt.dump_blocks) {
      const std::string block_dir = step_dir + "/blocks/consistency";
      if (!sharp::tools::MakeDir(block_dir, &error) || !DumpConsistencyTrace<Cfg>(trace, block_dir, &error)) {
        return Fail(error);
      }
    }
    uint64_t h = Fnv1a64(a_y.data.data(), a_y.data.size());
    h = Fnv1a64(a_pi.data.data(), a_pi.data.size(), h);
    h = Fnv1a64(a_wy.data.data(), a_wy.data.size(), h);
    h = Fnv1a64(a_wp.data.data(), a_wp.data.size(), h);
    std::string st_list;
    for (int r = 0; r < R; ++r) st_list += (r ? "," : "") + std::to_string(streams[r]);
    std::printf("step %zu: %s R=%d N=%d M=%d streams %s status kOk fnv1a64 %016" PRIx64
                " time %.3f ms (median of %d, %d thread%s)\n",
                i, opt.steps[i].c_str(), R, s.N, s.M, st_list.c_str(), h, median_ms, opt.repeat, opt.threads,
                opt.threads > 1 ? "s" : "");
    std::fflush(stdout);
  }
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  Options opt;
  const char* why = nullptr;
  if (!ParseArgs(argc, argv, &opt, &why)) return Usage(why);
  if (opt.help) {
    Usage(nullptr);
    return 0;
  }

  std::error_code ec;
  if (!std::filesystem::is_regular_file(opt.weights, ec)) return Fail(opt.weights + ": no such file");
  sharp::platform::AlignedFile blob_file;
  if (!sharp::platform::ReadFileAligned(opt.weights.c_str(), &blob_file)) {
    return Fail(opt.weights + ": cannot read");
  }
  sharp::tools::BlobFlags flags;
  std::string error;
  if (!sharp::tools::ReadBlobFlags(blob_file, &flags, &error)) return Fail(opt.weights + ": " + error);
  const bool biased = flags.biased_interaction;
  for (const std::string& d : opt.steps) {
    if (!std::filesystem::is_directory(d, ec)) return Fail(d + ": not a directory");
  }
  if (opt.multi_agent) {
    return biased ? ReplayMultiAgent<MaReplayConfig<true>>(opt, blob_file)
                  : ReplayMultiAgent<MaReplayConfig<false>>(opt, blob_file);
  }
  // The blob's preset picks the engine instantiation (docs/presets.md).
  if (flags.preset == "av2") return ReplayAv2(opt, blob_file, biased, opt.large);
  if (opt.large) return Fail("--large: the larger capacity is built for the av2 preset only (docs/presets.md)");
  if (flags.preset == "av1") return ReplayAv1(opt, blob_file, biased);
  if (flags.preset == "nus") return ReplayNuscenes(opt, blob_file, biased);
  if (flags.preset == "custom") return ReplayCustom(opt, blob_file, biased);
  return Fail(opt.weights + ": preset '" + flags.preset + "' has no engine in this tool (av2, av1, nus, custom)");
}
