// The tokens of one step, compacted to the real ones: valid agents (in row
// order, the focal agent first) then valid lanes. Every block between the
// encoders and the scene encoder works on this compact axis.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sharp::model {

template <class Cfg>
struct SceneTokens {
  static constexpr int kS = Cfg::kMaxTokens;
  static constexpr int kD = Cfg::kEmbedDim;

  int num_agents = 0;  // valid agents
  int num_lanes = 0;   // valid lanes
  int16_t row[size_t{kS}];     // input row (agent row for i < num_agents, else lane row)
  int16_t source[size_t{kS}];  // official token index (agent row, or input num_agents + lane row)
  float center[size_t{kS}][2];
  float angle[size_t{kS}];                          // agents: heading at the last history step; lanes: lane angle
  float id[size_t{kS}];                             // float32 token id
  alignas(64) float embed[size_t{kS}][size_t{kD}];  // encoder output + type embedding (no pos_embed)

  int count() const { return num_agents + num_lanes; }
};

}  // namespace sharp::model
