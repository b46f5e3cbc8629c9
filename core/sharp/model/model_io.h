// Model-level inputs and outputs of one streaming step for one focal agent.
//
// These are the official batch tensors of one row (`collate_fn` of
// src/datamodules/av2_dataset.py), without the batch dimension, in
// fixed-capacity arrays. Tokens whose key-valid flag is false are padding:
// they cost no work and their outputs are zero.
#pragma once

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

  float x_positions_diff[kN][kT][2];
  float x_velocity_diff[kN][kT];  // read only when Cfg::kHasSpeedFeature (AV2)
  bool x_valid_mask[kN][kT];
  bool x_key_valid_mask[kN];
  int32_t x_type[kN];  // x_attr[..., 2]: combined type 0..actor_types-1
  float x_centers[kN][2];
  float x_angles[kN][kA];  // the model reads the last entry (AV1: 20 copies, nuScenes: 14 window frames)
  int64_t agent_ids[kN];

  float lane_positions[kM][kP][2];
  float lane_centers[kM][2];
  float lane_angles[kM];
  bool lane_valid_mask[kM][kP];
  bool lane_key_valid_mask[kM];
  float lane_ids[kM];

  float origin[2];  // focal position at the last history step, world frame
  float theta;      // focal heading there
  float timestamp;  // seconds (AV2/AV1 step * 0.1, nuScenes (step - 1) * 0.5)
};

template <class Cfg>
struct ModelOutput {
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr int kOthers = Cfg::kMaxAgents - 1;

  float y_hat[kK][kTf][2];        // focal-agent frame, metres
  float pi[kK];                   // logits
  float probability[kK];          // softmax(pi)
  float y_hat_others[kOthers][kTf][2];  // agents 1..num_agents-1; zero for padding rows
  int num_others = 0;             // num_agents - 1
};

}  // namespace sharp
