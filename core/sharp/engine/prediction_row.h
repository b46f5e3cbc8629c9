// PredictionRow: one tracked agent's row of a world-frame step result, the
// part every engine fills alike (WorldTargetResult adds the other agents'
// trajectories; a multi-agent row is exactly this). World frame, metres;
// trajectories[k][i] is mode k's position (i + 1) frames after the window's
// last frame. Plain data; a row whose status is not kOk holds NaN modes.
#pragma once

#include <cstddef>
#include <cstdint>

#include "sharp/status.h"

namespace sharp::engine {

template <class Cfg>
struct PredictionRow {
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;

  int64_t track_id;  // SceneInput::target_ids[i]
  Status status;     // kOk: the fields below are valid (multi-agent: this row's checks)
  int32_t slot;      // its slot after the step; -1 if it has none
  bool new_stream;   // this prediction was its stream's first (no memory used)
  bool evicted;      // it took the slot of evicted_track_id (the slot policy)
  int64_t evicted_track_id;
  bool truncated;    // more agents or lanes passed the official rules than the model holds
                     // (the nearest were kept; preprocess.h)
  int32_t num_outliers;  // other agents left out by the lane-outlier rule: current position not
                         // within 5 m of a lane point kept for this target (preprocess.h); 0 on nuScenes
  double origin[2];  // the focal frame the model used (float32 values widened)
  double theta;
  double trajectories[size_t{kK}][size_t{kTf}][2];
  float probabilities[size_t{kK}];  // softmax of the model's logits (float32)
};

}  // namespace sharp::engine
