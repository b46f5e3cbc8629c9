// One streaming step's batch, read from a directory of .npy files named by the
// official batch keys (collate_fn of the official av2_dataset.py), validated,
// and split into per-row ModelInput<Cfg> for the engine. Tool code.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sharp/model/model_io.h"

namespace sharp::tools {

// The batch keys the model reads, in the official order.
extern const char* const kBatchKeys[17];

// Sizes the batch must respect (the engine's compile-time capacities).
struct BatchLimits {
  int max_agents;     // N
  int max_lanes;      // M
  int history_steps;  // T
  int lane_points;    // P
  int actor_types;    // x_attr[..., 2] must lie in [0, actor_types)
  int angle_steps;    // H: last axis of x_angles (AV2 10, AV1 20, nuScenes 14)
  bool has_speed;     // x_velocity_diff is read (AV2); else it may be absent and is zero
};

template <class Cfg>
constexpr BatchLimits LimitsOf() {
  return {Cfg::kMaxAgents, Cfg::kMaxLanes,  Cfg::kHistorySteps,    Cfg::kLanePoints,
          Cfg::kActorTypes, Cfg::kAngleSteps, Cfg::kHasSpeedFeature};
}

// The whole batch, dense, row-major with the batch dimension first.
struct StepBatch {
  int B = 0, N = 0, M = 0, T = 0, P = 0, H = 0;
  std::vector<float> x_positions_diff;  // [B,N,T,2]
  std::vector<float> x_velocity_diff;   // [B,N,T] (zeros when the preset has no speed feature)
  std::vector<uint8_t> x_valid_mask;    // [B,N,T]
  std::vector<uint8_t> x_key_valid_mask;  // [B,N]
  std::vector<int32_t> x_type;          // [B,N] x_attr[..., 2]
  std::vector<float> x_centers;         // [B,N,2]
  std::vector<float> x_angles;          // [B,N,H]
  std::vector<int64_t> agent_ids;       // [B,N]
  std::vector<float> lane_positions;    // [B,M,P,2]
  std::vector<float> lane_centers;      // [B,M,2]
  std::vector<float> lane_angles;       // [B,M]
  std::vector<uint8_t> lane_valid_mask;   // [B,M,P]
  std::vector<uint8_t> lane_key_valid_mask;  // [B,M]
  std::vector<float> lane_ids;          // [B,M]
  std::vector<float> origin;            // [B,2]
  std::vector<float> theta;             // [B]
  std::vector<float> timestamp;         // [B]
};

// Reads and validates `dir`/<key>.npy for every batch key. False with a
// message naming the file and the defect on any problem (missing file, wrong
// dtype, rank or shape, sizes that disagree between files, N or M over the
// limits, a type outside [0, actor_types), a non-finite value).
bool ReadStepBatch(const std::string& dir, const BatchLimits& limits, StepBatch* out, std::string* error);

// Row `b` of `batch` as the engine's input. The batch must have passed
// ReadStepBatch with limits no larger than Cfg's capacities.
template <class Cfg>
void FillModelInput(const StepBatch& s, int b, ModelInput<Cfg>* in) {
  const int N = s.N, M = s.M, T = s.T, P = s.P, H = s.H;
  in->num_agents = N;
  in->num_lanes = M;
  for (int n = 0; n < N; ++n) {
    const size_t bn = static_cast<size_t>(b) * N + n;
    for (int t = 0; t < T; ++t) {
      const size_t bnt = bn * T + t;
      in->x_positions_diff[n][t][0] = s.x_positions_diff[bnt * 2];
      in->x_positions_diff[n][t][1] = s.x_positions_diff[bnt * 2 + 1];
      in->x_velocity_diff[n][t] = s.x_velocity_diff[bnt];
      in->x_valid_mask[n][t] = s.x_valid_mask[bnt] != 0;
    }
    for (int h = 0; h < H; ++h) in->x_angles[n][h] = s.x_angles[bn * H + h];
    in->x_key_valid_mask[n] = s.x_key_valid_mask[bn] != 0;
    in->x_type[n] = s.x_type[bn];
    in->x_centers[n][0] = s.x_centers[bn * 2];
    in->x_centers[n][1] = s.x_centers[bn * 2 + 1];
    in->agent_ids[n] = s.agent_ids[bn];
  }
  for (int m = 0; m < M; ++m) {
    const size_t bm = static_cast<size_t>(b) * M + m;
    for (int p = 0; p < P; ++p) {
      const size_t bmp = bm * P + p;
      in->lane_positions[m][p][0] = s.lane_positions[bmp * 2];
      in->lane_positions[m][p][1] = s.lane_positions[bmp * 2 + 1];
      in->lane_valid_mask[m][p] = s.lane_valid_mask[bmp] != 0;
    }
    in->lane_centers[m][0] = s.lane_centers[bm * 2];
    in->lane_centers[m][1] = s.lane_centers[bm * 2 + 1];
    in->lane_angles[m] = s.lane_angles[bm];
    in->lane_key_valid_mask[m] = s.lane_key_valid_mask[bm] != 0;
    in->lane_ids[m] = s.lane_ids[bm];
  }
  in->origin[0] = s.origin[static_cast<size_t>(b) * 2];
  in->origin[1] = s.origin[static_cast<size_t>(b) * 2 + 1];
  in->theta = s.theta[b];
  in->timestamp = s.timestamp[b];
}

}  // namespace sharp::tools
