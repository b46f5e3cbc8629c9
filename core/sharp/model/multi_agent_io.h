// Outputs of one multi-agent step (MultiAgentModel::Step) for one scene.
//
// A scene has R rows: row 0 is the reference agent (the official focal
// agent), rows 1.. the other agents of the scene (the official scored
// agents). Each row is the single-agent model in that row's own frame; the
// consistency module then predicts K "worlds": world k holds one trajectory
// per row (mode k of every row, refined jointly) and one probability for the
// whole world.
//
// Frames: every trajectory is in its OWN row's frame (origin and heading of
// that row's ModelInput), as the official model returns it. To get world
// coordinates: p @ [[cos t, sin t], [-sin t, cos t]] + origin of that row.
// Rows >= num_rows are zero.
#pragma once

#include <cstddef>

namespace sharp {

template <class Cfg>
struct MultiAgentOutput {
  static constexpr int kR = Cfg::kMaxRows;
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;

  int num_rows = 0;

  // Each row's single-agent output (official out['y_hat'][..., :2] and out['pi']).
  float y_hat[size_t{kR}][size_t{kK}][size_t{kTf}][2];
  float pi[size_t{kR}][size_t{kK}];           // logits
  float probability[size_t{kR}][size_t{kK}];  // softmax over that row's modes

  // The consistency module's worlds (official scene_out['y_hat'], ['pi']).
  float world_y_hat[size_t{kK}][size_t{kR}][size_t{kTf}][2];  // world k, row r, in row r's frame
  float world_pi[size_t{kK}];                                 // one logit per world
  float world_probability[size_t{kK}];                        // softmax(world_pi), float32
};

}  // namespace sharp
