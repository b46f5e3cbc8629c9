// What one stream (one focal agent) remembers between steps: the official
// memory_dict, compacted.
//
// Only the tokens that were real (key-valid) at the previous step are kept,
// agents first then lanes, in their input order: padding tokens are masked
// out of every attention, so dropping them changes nothing but the summation
// length. Hence x_mask is implicit (all stored tokens are valid) and
// x_type_mask is `index < num_agents`. Ids are stored as the model compares
// them: float32 (int64 agent ids converted, lane ids as given).
//
// "No previous step" is a state (has_previous == false), not a code path of
// the caller: the first Step after a reset uses the current scene as memory,
// as the official model does when memory_dict is None.
//
// Plain data of fixed size, trivially copyable; reset means all bytes zero.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sharp {

template <class Cfg>
struct StreamState {
  static constexpr int kMaxTokens = Cfg::kMaxTokens;
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;

  bool has_previous;  // false after a reset: the next step is a stream's first
  int32_t num_tokens;  // stored tokens
  int32_t num_agents;  // of which agents: [0, num_agents); lanes after
  float origin[2];     // that step's origin, world frame
  float theta;         // that step's heading
  float timestamp;     // that step's timestamp (seconds)
  float ids[size_t{kMaxTokens}];                // float32 token ids (cache_ids)
  int16_t source_index[size_t{kMaxTokens}];     // each token's index in that step's official token axis
                                                // (agent row i -> i, lane row j -> num_agents_input + j)
  float x_mode[size_t{kK}][size_t{kD}];         // mode features after the trajectory relay
  float glo_y_hat[size_t{kK}][size_t{kTf}][2];  // predictions @ R^-1: world-oriented, relative to origin
  alignas(64) float x_encoder[size_t{kMaxTokens}][size_t{kD}];  // encoded scene after the scene encoder's `norm`

  bool IsAgent(int token) const { return token < num_agents; }
};

}  // namespace sharp
