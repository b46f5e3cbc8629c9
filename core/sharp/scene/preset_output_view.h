// Non-template view of ModelInput<Cfg> / PreprocessInfo<Cfg> for the
// preprocessing of every dataset (preprocess.h, preprocess_av1.h,
// preprocess_nuscenes.h), whose window length T and centerline length P are
// fixed by the dataset. Lets the preprocessing live in one .cpp per dataset
// for every capacity.
#pragma once

#include <cstdint>
#include <type_traits>

#include "sharp/model/model_io.h"

namespace sharp {
namespace scene {

template <class Cfg>
struct PreprocessInfo;  // preprocess.h

namespace detail {

template <int T, int P>
struct PresetOutputView {
  int max_agents;
  int max_lanes;
  int* num_agents;
  int* num_lanes;
  float (*x_positions_diff)[size_t{T}][2];
  float (*x_velocity_diff)[size_t{T}];  // null where the configuration has no speed feature
  bool (*x_valid_mask)[size_t{T}];
  bool* x_key_valid_mask;
  int32_t* x_type;
  float (*x_centers)[2];
  // x_angles[r * angle_steps + a]: the model reads entry angle_steps - 1
  // (ModelInput's kAngleSteps: the official x_angles' last axis; T where a
  // configuration keeps only the window).
  float* x_angles;
  int angle_steps;
  int64_t* agent_ids;
  float (*lane_positions)[size_t{P}][2];
  float (*lane_centers)[2];
  float* lane_angles;
  bool (*lane_valid_mask)[size_t{P}];
  bool* lane_key_valid_mask;
  float* lane_ids;
  float* origin;
  float* theta;
  float* timestamp;
  bool* truncated;
  bool* agents_truncated;
  bool* lanes_truncated;
  int* official_num_agents;
  int* official_num_lanes;
  int* num_outliers;
  int16_t* agent_track_index;
  int16_t* lane_index;
};

// x_velocity_diff where ModelInput has it (it is unused without the speed feature).
template <int T, class In>
auto VelocityDiff(In& in, int) -> decltype(static_cast<float (*)[T]>(in.x_velocity_diff)) {
  return in.x_velocity_diff;
}
template <int T, class In>
float (*VelocityDiff(In&, long))[size_t{T}] {
  return nullptr;
}

template <int T, int P, class Cfg>
PresetOutputView<T, P> MakePresetView(ModelInput<Cfg>& in, PreprocessInfo<Cfg>& info) {
  static_assert(Cfg::kHistorySteps == T, "the preset's window length (T_h) differs from the configuration's");
  static_assert(Cfg::kLanePoints == P, "the preset's centerline length differs from the configuration's");
  // NOLINTNEXTLINE(bugprone-sizeof-expression): an array extent, not a pointer
  static_assert(sizeof in.x_angles[0] / sizeof in.x_angles[0][0] >= T, "x_angles holds at least the window");
  static_assert(Cfg::kMaxAgents <= 32767 && Cfg::kMaxLanes <= 32767, "token indices are int16");
  return PresetOutputView<T, P>{Cfg::kMaxAgents,
                                Cfg::kMaxLanes,
                                &in.num_agents,
                                &in.num_lanes,
                                in.x_positions_diff,
                                VelocityDiff<T>(in, 0),
                                in.x_valid_mask,
                                in.x_key_valid_mask,
                                in.x_type,
                                in.x_centers,
                                &in.x_angles[0][0],
                                // NOLINTNEXTLINE(bugprone-sizeof-expression): an array extent, not a pointer
                                static_cast<int>(sizeof in.x_angles[0] / sizeof in.x_angles[0][0]),
                                in.agent_ids,
                                in.lane_positions,
                                in.lane_centers,
                                in.lane_angles,
                                in.lane_valid_mask,
                                in.lane_key_valid_mask,
                                in.lane_ids,
                                in.origin,
                                &in.theta,
                                &in.timestamp,
                                &info.truncated,
                                &info.agents_truncated,
                                &info.lanes_truncated,
                                &info.official_num_agents,
                                &info.official_num_lanes,
                                &info.num_outliers,
                                info.agent_track_index,
                                info.lane_index};
}

}  // namespace detail
}  // namespace scene
}  // namespace sharp
