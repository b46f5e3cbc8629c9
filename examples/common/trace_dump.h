// Writes an engine StepTrace as .npy files, one per block, for the per-block
// goldens of tests/python/test_engine_parity.py. Tool code (allocates).
//
// Files (S = num_agents + num_lanes of the step, official token axis):
//   token_valid [S] bool, agent_encoder [N,D], lane_encoder [M,D], tokens [S,D],
//   pos_embed [S,D], streamed [S,D], scene_encoded [S,D], decoder_modes [K,D],
//   y_hat_decoder [K,T_f,2], pi_decoder [K], modes_relayed [K,D],
//   has_previous [] bool, and when has_previous: relay_index [] int64,
//   memory_pose [4], previous_y_hat [K,T_f,2], target_count [K] int64,
//   target_members [K,L] int64 (-1 padded), target_sets [K,L,D] (zero padded),
//   with L = max target_count.
#pragma once

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "common/npy.h"
#include "sharp/model/step_trace.h"

namespace sharp::tools {

namespace trace_detail {

inline bool Put(const std::string& dir, const char* name, NpyArray a, std::string* error) {
  return WriteNpy(dir + "/" + name + ".npy", a, error);
}

inline NpyArray Floats(std::vector<int64_t> shape, const float* p) { return MakeFloat32Array(shape, p); }

inline NpyArray Ints(std::vector<int64_t> shape, const std::vector<int64_t>& v) {
  NpyArray a;
  a.dtype = NpyDtype::kInt64;
  a.shape = std::move(shape);
  a.data.resize(v.size() * sizeof(int64_t));
  if (!v.empty()) std::memcpy(a.data.data(), v.data(), a.data.size());
  return a;
}

inline NpyArray Bools(std::vector<int64_t> shape, const bool* p, size_t n) {
  NpyArray a;
  a.dtype = NpyDtype::kBool;
  a.shape = std::move(shape);
  a.data.resize(n);
  for (size_t i = 0; i < n; ++i) a.data[i] = p[i] ? 1 : 0;
  return a;
}

}  // namespace trace_detail

template <class Cfg>
bool DumpStepTrace(const StepTrace<Cfg>& t, const std::string& dir, std::string* error) {
  using namespace trace_detail;
  constexpr int D = Cfg::kEmbedDim, K = Cfg::kNumModes, Tf = Cfg::kFutureSteps;
  const int N = t.num_agents, M = t.num_lanes, S = N + M;
  if (N < 0 || M < 0 || N > Cfg::kMaxAgents || M > Cfg::kMaxLanes) {
    *error = "trace has impossible token counts";
    return false;
  }
  bool ok = Put(dir, "token_valid", Bools({S}, t.token_valid, static_cast<size_t>(S)), error) &&
            Put(dir, "agent_encoder", Floats({N, D}, &t.agent_encoder[0][0]), error) &&
            Put(dir, "lane_encoder", Floats({M, D}, &t.lane_encoder[0][0]), error) &&
            Put(dir, "tokens", Floats({S, D}, &t.tokens[0][0]), error) &&
            Put(dir, "pos_embed", Floats({S, D}, &t.pos_embed[0][0]), error) &&
            Put(dir, "streamed", Floats({S, D}, &t.streamed[0][0]), error) &&
            Put(dir, "scene_encoded", Floats({S, D}, &t.scene_encoded[0][0]), error) &&
            Put(dir, "decoder_modes", Floats({K, D}, &t.decoder_modes[0][0]), error) &&
            Put(dir, "y_hat_decoder", Floats({K, Tf, 2}, &t.y_hat_decoder[0][0][0]), error) &&
            Put(dir, "pi_decoder", Floats({K}, t.pi_decoder), error) &&
            Put(dir, "modes_relayed", Floats({K, D}, &t.modes_relayed[0][0]), error) &&
            Put(dir, "has_previous", Bools({}, &t.has_previous, 1), error);
  if (!ok || !t.has_previous) return ok;
  int L = 0;
  for (int k = 0; k < K; ++k) {
    if (t.target_count[k] < 0 || t.target_count[k] > Cfg::kMaxTokens) {
      *error = "trace has an impossible target_count";
      return false;
    }
    L = std::max(L, t.target_count[k]);
  }
  std::vector<int64_t> counts(K), members(static_cast<size_t>(K) * L, -1);
  std::vector<float> sets(static_cast<size_t>(K) * L * D, 0.0f);
  for (int k = 0; k < K; ++k) {
    counts[k] = t.target_count[k];
    for (int j = 0; j < t.target_count[k]; ++j) {
      members[static_cast<size_t>(k) * L + j] = t.target_members[k][j];
      std::memcpy(&sets[(static_cast<size_t>(k) * L + j) * D], t.target_sets[k][j], sizeof(float) * D);
    }
  }
  return Put(dir, "relay_index", Ints({}, {static_cast<int64_t>(t.relay_index)}), error) &&
         Put(dir, "memory_pose", Floats({4}, t.memory_pose), error) &&
         Put(dir, "previous_y_hat", Floats({K, Tf, 2}, &t.previous_y_hat[0][0][0]), error) &&
         Put(dir, "target_count", Ints({K}, counts), error) &&
         Put(dir, "target_members", Ints({K, L}, members), error) &&
         Put(dir, "target_sets", Floats({K, L, D}, sets.data()), error);
}

}  // namespace sharp::tools
