// sharp_flop_model_check: the analytic FLOP model (flop_model.h) against the
// FLOPs the engine's GEMMs actually perform.
//
//   sharp_flop_model_check [--weights BLOB]
//
// The link wraps sharp::ops::GemmNT, GemmNN and GemmPacked (ld --wrap,
// see tests/bench/CMakeLists.txt): every call adds 2*m*n*k to a counter, then
// runs the real kernel. It also wraps sharp::ops::AttendShortSequences and
// AttendKeyMajor, the register kernels that compute attention without
// GEMM calls: a call that computes its arguments adds both products (Q K^T
// and P V) of every sequence and head it covers. For first and streaming steps of several scenes
// (full, typical, worst, a small one, partially valid ones with padding rows)
// the counted FLOPs must equal CountStepFlops of the step's token and
// target-set counts exactly. Deterministic, about a second: a ctest test.
// Exit 0 pass, 1 mismatch, 77 skipped (the GEMM entry points were never called:
// the engine's kernels changed names, the model must be re-checked by hand).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

#include "bench_common.h"
#include "flop_model.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/ops/attention.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"

namespace {
double g_counted = 0.0;
long g_calls = 0;

// Both products (Q K^T and P V) of every sequence and head the arguments cover.
void CountAttention(const sharp::ops::AttendArgs& a) {
  const int heads = a.head_count < 0 ? a.heads - a.head_begin : a.head_count;
  g_counted += 2.0 * 2.0 * a.batch * heads * a.queries_per_seq * a.keys_per_seq * a.head_dim;
  ++g_calls;
}
}  // namespace

// ld --wrap=<mangled name> (tests/bench/CMakeLists.txt) for every GEMM entry
// point of the engine: its calls land in __wrap_*, which count 2*m*n*k and
// call __real_* (the original). The parameters are declared opaquely
// (references and pointers are pointers in the ABI), so this file does not
// depend on the kernels' types. GemmNT/GemmNN are strong references (they
// also pull gemm.o out of the archive); GemmPacked is weak, so the link
// succeeds on engines without it.
#define SHARP_NT _ZN5sharp3ops6GemmNTEiiiPKfiS2_iPfiRKNS0_8EpilogueEPNS0_11GemmScratchE
#define SHARP_NN _ZN5sharp3ops6GemmNNEiiiPKfiS2_iPfiRKNS0_8EpilogueEPNS0_11GemmScratchE
#define SHARP_PACKED _ZN5sharp3ops10GemmPackedEiiiPKfiRKNS0_10PackedViewEPfiRKNS0_8EpilogueE
#define SHARP_SHORT _ZN5sharp3ops20AttendShortSequencesERKNS0_10AttendArgsE
#define SHARP_KEY_MAJOR _ZN5sharp3ops14AttendKeyMajorERKNS0_10AttendArgsEPf
#define SHARP_CAT2(a, b) a##b
#define SHARP_CAT(a, b) SHARP_CAT2(a, b)
extern "C" {
void SHARP_CAT(__real_, SHARP_NT)(int, int, int, const float*, int, const float*, int, float*, int, const void*,
                                  void*);
void SHARP_CAT(__real_, SHARP_NN)(int, int, int, const float*, int, const float*, int, float*, int, const void*,
                                  void*);
void SHARP_CAT(__real_, SHARP_PACKED)(int, int, int, const float*, int, const void*, float*, int,
                                      const void*) __attribute__((weak));

bool SHARP_CAT(__real_, SHARP_SHORT)(const sharp::ops::AttendArgs&);
bool SHARP_CAT(__real_, SHARP_KEY_MAJOR)(const sharp::ops::AttendArgs&, float*);

bool SHARP_CAT(__wrap_, SHARP_SHORT)(const sharp::ops::AttendArgs& a) {
  const bool computed = SHARP_CAT(__real_, SHARP_SHORT)(a);
  if (computed) CountAttention(a);
  return computed;
}

bool SHARP_CAT(__wrap_, SHARP_KEY_MAJOR)(const sharp::ops::AttendArgs& a, float* scratch) {
  const bool computed = SHARP_CAT(__real_, SHARP_KEY_MAJOR)(a, scratch);
  if (computed) CountAttention(a);
  return computed;
}

void SHARP_CAT(__wrap_, SHARP_NT)(int m, int n, int k, const float* a, int lda, const float* w, int ldw, float* c,
                                  int ldc, const void* ep, void* s) {
  g_counted += 2.0 * m * n * k;
  ++g_calls;
  SHARP_CAT(__real_, SHARP_NT)(m, n, k, a, lda, w, ldw, c, ldc, ep, s);
}
void SHARP_CAT(__wrap_, SHARP_NN)(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
                                  int ldc, const void* ep, void* s) {
  g_counted += 2.0 * m * n * k;
  ++g_calls;
  SHARP_CAT(__real_, SHARP_NN)(m, n, k, a, lda, b, ldb, c, ldc, ep, s);
}
void SHARP_CAT(__wrap_, SHARP_PACKED)(int m, int n, int k, const float* a, int lda, const void* w, float* c, int ldc,
                                      const void* ep) {
  g_counted += 2.0 * m * n * k;
  ++g_calls;
  SHARP_CAT(__real_, SHARP_PACKED)(m, n, k, a, lda, w, c, ldc, ep);
}
}

namespace {

using namespace sharp::bench;

Model g_model;
sharp::model::PanelBuffer<Model> g_panels;  // packed at Init into this buffer
Input g_prev, g_cur;
Output g_output;
Trace g_trace;
sharp::WeightBlob g_blob;
sharp::platform::AlignedFile g_file;

// Drops agents/lanes to padding (key-valid false) so that compact counts differ from N/M.
void Thin(Input* in, int agent_every, int lane_every) {
  for (int r = 1; r < in->num_agents; ++r) {
    if (agent_every && r % agent_every == 0) {
      in->x_key_valid_mask[r] = false;
      for (int t = 0; t < Cfg::kHistorySteps; ++t) in->x_valid_mask[r][t] = false;
    }
  }
  for (int r = 0; r < in->num_lanes; ++r) {
    if (lane_every && r % lane_every == 0) {
      in->lane_key_valid_mask[r] = false;
      for (int p = 0; p < Cfg::kLanePoints; ++p) in->lane_valid_mask[r][p] = false;
    }
  }
}

// One step counted; false on a mismatch.
bool Check(const char* what, const Input& in, int mem_agents, int mem_lanes, bool force) {
  if (force) ForceEndpointsAtFocal(&g_model, 0);
  g_counted = 0.0;
  g_calls = 0;
  const sharp::Status st = g_model.Step(0, in, &g_output, &g_trace);
  if (st != sharp::Status::kOk) {
    std::printf("FAIL %s: Step returned %s\n", what, sharp::StatusName(st));
    return false;
  }
  const StepCounts c = CountsFromTrace(g_trace, mem_agents, mem_lanes);
  const StepFlops f = CountStepFlops(c);
  const bool equal = g_counted == f.total();
  std::printf("%s %-34s agents %3d lanes %3d mem %3d/%3d sets [%d %d %d %d %d %d]: model %.0f counted %.0f (%ld GEMMs)\n",
              equal ? "ok  " : "FAIL", what, c.agents, c.lanes, c.memory_agents, c.memory_lanes, c.target_count[0],
              c.target_count[1], c.target_count[2], c.target_count[3], c.target_count[4], c.target_count[5], f.total(),
              g_counted, g_calls);
  return equal;
}

int Count(const Input& in, bool agents) {
  int n = 0;
  for (int r = 0; r < (agents ? in.num_agents : in.num_lanes); ++r) n += (agents ? in.x_key_valid_mask[r] : in.lane_key_valid_mask[r]) ? 1 : 0;
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  std::string flag;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--weights" && i + 1 < argc) flag = argv[++i];
  }
  const std::string path = LoadBenchBlob(flag, "sharp_flop_model_check", &g_file, &g_blob);
  if (path.empty()) {
    std::printf("FAIL: no usable weight blob (--weights, SHARP_BENCH_BLOB or SHARP_TESTDATA)\n");
    return 1;
  }
  const sharp::Status s = g_model.Init(g_blob, g_panels.panels());
  if (s != sharp::Status::kOk) {
    std::printf("FAIL: %s: %s\n", path.c_str(), sharp::StatusName(s));
    return 1;
  }
  struct Case {
    const char* name;
    SceneKind kind;
    int agent_every, lane_every;  // thin to padding (0 = keep all)
    bool force;                   // endpoints on the focal agent (full target sets for kWorst)
  };
  const Case cases[] = {
      {"full", SceneKind::kFull, 0, 0, false},      {"typical", SceneKind::kTypical, 0, 0, false},
      {"worst (full target sets)", SceneKind::kWorst, 0, 0, true},
      {"worst, natural sets", SceneKind::kWorst, 0, 0, false},
      {"full with padding rows", SceneKind::kFull, 3, 5, false},
      {"typical, sparse", SceneKind::kTypical, 2, 2, true},
  };
  bool ok = true;
  long calls = 0;
  for (const Case& c : cases) {
    MakeScene(c.kind, 1, &g_prev);
    MakeScene(c.kind, 2, &g_cur);
    Thin(&g_prev, c.agent_every, c.lane_every);
    Thin(&g_cur, c.agent_every ? c.agent_every + 1 : 0, c.lane_every ? c.lane_every + 1 : 0);  // other counts
    g_cur.timestamp = g_prev.timestamp + 1.0f;
    g_model.ResetStream(0);
    std::string first = std::string(c.name) + ", first";
    std::string streaming = std::string(c.name) + ", streaming";
    ok = Check(first.c_str(), g_prev, 0, 0, false) && ok;
    calls += g_calls;
    ok = Check(streaming.c_str(), g_cur, Count(g_prev, true), Count(g_prev, false), c.force) && ok;
    calls += g_calls;
  }
  if (calls == 0) {
    std::printf("SKIP: GemmNT/GemmNN were never called (engine kernels renamed?): update the --wrap list\n");
    return 77;
  }
  std::printf(ok ? "PASS: the FLOP model equals the counted GEMM FLOPs\n" : "FAIL: FLOP model mismatch\n");
  return ok ? 0 : 1;
}
