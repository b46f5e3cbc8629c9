// Per-block outputs of one Step, for parity tests that must name the block
// that diverges. Pass a StepTrace to SharpModel::Step to fill it; with a null
// pointer nothing is written and nothing is spent.
//
// Layout: rows on the official token axis of that step, i.e. agent row i at
// index i and lane row j at index num_agents + j (num_agents/num_lanes of the
// ModelInput, padding included). Rows of tokens that are padding (key-valid
// false) are not computed by the engine: they are zero here and token_valid
// says which rows are real. Compare only valid rows.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sharp {

template <class Cfg>
struct StepTrace {
  static constexpr int kN = Cfg::kMaxAgents;
  static constexpr int kM = Cfg::kMaxLanes;
  static constexpr int kS = Cfg::kMaxTokens;
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;

  int num_agents;  // of the input (official N)
  int num_lanes;   // of the input (official M)
  bool token_valid[size_t{kS}];

  float agent_encoder[size_t{kN}][size_t{kD}];  // after the max over time (before the type embedding)
  float lane_encoder[size_t{kM}][size_t{kD}];   // after the max over points (before the type embedding)
  float tokens[size_t{kS}][size_t{kD}];         // encoders + type embeddings (official x_encoder before pos_embed)
  float pos_embed[size_t{kS}][size_t{kD}];      // pos_embed([x, y, cos, sin])

  // Memory read (only when has_previous).
  bool has_previous;
  int relay_index;
  float memory_pose[4];                 // [dt, dtheta, dx, dy]
  float previous_y_hat[size_t{kK}][size_t{kTf}][2];  // previous predictions re-projected into this frame

  // Target-centric context (only when has_previous): the official compressed
  // layout, i.e. each mode's set members in token order.
  int target_count[size_t{kK}];
  int16_t target_members[size_t{kK}][size_t{kS}];         // official token index of each member
  float target_sets[size_t{kK}][size_t{kS}][size_t{kD}];  // rows [0, target_count[k])

  float streamed[size_t{kS}][size_t{kD}];       // after the instance-aware context streamer
  float scene_encoded[size_t{kS}][size_t{kD}];  // after the scene encoder and `norm`
  float decoder_modes[size_t{kK}][size_t{kD}];  // decoder output (before the relay)
  float y_hat_decoder[size_t{kK}][size_t{kTf}][2];
  float pi_decoder[size_t{kK}];
  float modes_relayed[size_t{kK}][size_t{kD}];  // x_mode after the relay (= decoder_modes at a first step)
};

}  // namespace sharp
