// Model-level inputs and outputs of one streaming step for one focal agent.
//
// These are the official batch tensors of one row (`collate_fn` of
// src/datamodules/av2_dataset.py), without the batch dimension, in
// fixed-capacity arrays. Tokens whose key-valid flag is false are padding:
// they cost no work and their outputs are zero.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sharp {

template <class Cfg>
// NOLINTNEXTLINE(cppcoreguidelines-pro-type-member-init): filled by the preprocessing before a step reads it
struct ModelInput {
  static constexpr int kN = Cfg::kMaxAgents;
  static constexpr int kM = Cfg::kMaxLanes;
  static constexpr int kT = Cfg::kHistorySteps;
  static constexpr int kP = Cfg::kLanePoints;
  static constexpr int kA = Cfg::kAngleSteps;

  int num_agents = 0;  // rows in use (N of the batch, padding included); agent 0 is the focal agent
  int num_lanes = 0;   // rows in use (M of the batch)

  float x_positions_diff[size_t{kN}][size_t{kT}][2];
  float x_velocity_diff[size_t{kN}][size_t{kT}];  // read only when Cfg::kHasSpeedFeature (AV2)
  bool x_valid_mask[size_t{kN}][size_t{kT}];
  bool x_key_valid_mask[size_t{kN}];
  int32_t x_type[size_t{kN}];  // x_attr[..., 2]: combined type 0..actor_types-1
  float x_centers[size_t{kN}][2];
  // the model reads the last entry of x_angles (AV1: 20 copies, nuScenes: 14 window frames)
  float x_angles[size_t{kN}][size_t{kA}];
  int64_t agent_ids[size_t{kN}];

  float lane_positions[size_t{kM}][size_t{kP}][2];
  float lane_centers[size_t{kM}][2];
  float lane_angles[size_t{kM}];
  bool lane_valid_mask[size_t{kM}][size_t{kP}];
  bool lane_key_valid_mask[size_t{kM}];
  float lane_ids[size_t{kM}];

  float origin[2];  // focal position at the last history step, world frame
  float theta;      // focal heading there
  float timestamp;  // seconds (AV2/AV1 step * 0.1, nuScenes (step - 1) * 0.5)
};

template <class Cfg>
struct ModelOutput {
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr int kOthers = Cfg::kMaxAgents - 1;

  float y_hat[size_t{kK}][size_t{kTf}][2];              // focal-agent frame, metres
  float pi[size_t{kK}];                                 // logits
  float probability[size_t{kK}];                        // softmax(pi)
  float y_hat_others[size_t{kOthers}][size_t{kTf}][2];  // agents 1..num_agents-1; zero for padding rows
  int num_others = 0;             // num_agents - 1
};

}  // namespace sharp
