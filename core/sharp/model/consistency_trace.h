// Per-block values of one consistency-module pass, for parity tests that must
// name the block that diverges. Pass a ConsistencyTrace to
// MultiAgentModel::Step to fill it; a null pointer costs nothing.
//
// Layouts follow the official tensors of one scene (batch axis removed):
// blocks1 works on rows x modes ([R][K][D], official x_encoder.view(B*N, K, D)),
// blocks2 and after on worlds x rows ([K][R][D]). Rows >= num_rows are zero.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sharp {

template <class Cfg>
struct ConsistencyTrace {
  static constexpr int kR = Cfg::kMaxRows;
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr int kBlocks = 3;  // blocks1 and blocks2 depth

  int num_rows;
  float pos_embed[size_t{kR}][size_t{kD}];  // pos_embed([dx, dy, cos, sin]) relative to row 0, world frame
  int32_t type_index[size_t{kR}];           // actor_type_embed row: 0 reference, 1 moving, 2 standing (SA endpoints)
  float tokens[size_t{kR}][size_t{kK}][size_t{kD}];            // x_modes + (pos_embed + type token): input of blocks1
  float blocks1[kBlocks][size_t{kR}][size_t{kK}][size_t{kD}];  // after blocks1.{i}
  float blocks2[kBlocks][size_t{kK}][size_t{kR}][size_t{kD}];  // after blocks2.{i}
  float x_mode[size_t{kK}][size_t{kR}][size_t{kD}];            // after `norm` (what the memory stores)
  float y_hat[size_t{kK}][size_t{kR}][size_t{kTf}][2];         // loc head, each row in its own frame
  bool standing[size_t{kR}];      // by the module's own endpoints: left out of the score pool
  int32_t pooled_count;           // rows in the pool (before max(., 1))
  float pooled[size_t{kK}][size_t{kD}];  // pooled world features (input of the pi head)
  float pi[size_t{kK}];                  // world logits
};

}  // namespace sharp
