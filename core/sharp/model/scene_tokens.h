// The tokens of one step, compacted to the real ones: valid agents (in row
// order, the focal agent first) then valid lanes. Every block between the
// encoders and the scene encoder works on this compact axis.
#pragma once

#include <cstdint>

namespace sharp::model {

template <class Cfg>
struct SceneTokens {
  static constexpr int kS = Cfg::kMaxTokens;
  static constexpr int kD = Cfg::kEmbedDim;

  int num_agents = 0;  // valid agents
  int num_lanes = 0;   // valid lanes
  int16_t row[kS];     // input row (agent row for i < num_agents, else lane row)
  int16_t source[kS];  // official token index (agent row, or input num_agents + lane row)
  float center[kS][2];
  float angle[kS];     // agents: heading at the last history step; lanes: lane angle
  float id[kS];        // float32 token id
  alignas(64) float embed[kS][kD];  // encoder output + type embedding (no pos_embed)

  int count() const { return num_agents + num_lanes; }
};

}  // namespace sharp::model
