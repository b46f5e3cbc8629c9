// Target-centric encoder (only when a previous step exists): for each mode k,
// the scene tokens around the endpoint that the previous step predicted for
// that mode.
//
//   endpoint e_k = previous[k][target_offset] (re-projected into this frame),
//   heading h_k = atan2 of previous[k][offset] - previous[k][offset - 4];
//   set_k = tokens with |center - e_k| <= 30 m (strictly greater is out),
//           plus token 0 (the focal agent) always, in token order
//           (every token with `all_tokens`: profiling only, see Forward);
//   member feature = token (type-embedded, WITHOUT pos_embed)
//                    + target_pos_embed([center - e_k, cos(a - h_k), sin(a - h_k)])
//                    (translated, not rotated, into the endpoint frame);
//   official quirk `target_encoder[:, 0] = 0`: it indexes the MODE axis, so
//   mode 0's whole set enters the blocks as zeros (copied here);
//   2 self-attention blocks over each set, target_norm, + target_center_embed(e_k).
// Modes are independent tasks; how the sets are compacted: above the class.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#include "sharp/model/positional_embedding.h"
#include "sharp/model/scene_tokens.h"
#include "sharp/model/scratch.h"
#include "sharp/model/transformer_blocks.h"
#include "sharp/model/weights.h"
#include "sharp/ops/float_math.h"
#include "sharp/ops/layer_norm.h"

namespace sharp::model {

template <class Cfg>
struct TargetSets {
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kS = Cfg::kMaxTokens;
  static constexpr int kD = Cfg::kEmbedDim;
  int count[size_t{kK}];
  int16_t member[size_t{kK}][size_t{kS}];  // compact token index of each member
  alignas(64) float feat[size_t{kK}][size_t{kS}][size_t{kD}];
};

// The official code pads the sets to a common length and masks the padding;
// here each set is compacted, which is the same computation without the
// masked keys. Modes are independent tasks (run on the engine's workers).
// Exact rewrite for mode 0: its members all enter as the same
// (zero) vector and every block treats rows alike, so all its rows stay equal;
// the blocks run on one row, which is copied to the others (the attention of
// one key instead of n equal keys differs only by rounding).
template <class Cfg>
class TargetCentricEncoder {
 public:
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kS = Cfg::kMaxTokens;
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr int kOffset = Cfg::kTargetOffset;
  static constexpr int kHeadingLag = 4;
  static constexpr BlockDims kDims{Cfg::kEmbedDim, Cfg::kNumHeads, Cfg::kMlpHidden};
  // Scratch of one mode (one task).
  static constexpr size_t kModeScratchFloats =
      MaxOf(Pad16(static_cast<size_t>(kS) * 4) + Pad16(static_cast<size_t>(kS) * kD),
            SelfAttentionBlockScratchFloats(kS, kS, kDims, 1)) +
      3 * Pad16(kD);
  static constexpr size_t ScratchFloats(int workers) { return static_cast<size_t>(workers) * kModeScratchFloats; }

  // previous: [K][T_f][2] previous predictions in this frame. all_tokens:
  // every token joins every set whatever its distance (the work of the
  // worst geometry, every token within 30 m of every endpoint; profiling
  // only, SharpModel::SetProfileFullTargetSets); false is the model.
  static void Forward(const SharpWeights& w, const SceneTokens<Cfg>& tok, const float* previous,
                      TargetSets<Cfg>* out, Scratch scratch, const Exec& ex, bool all_tokens = false) {
    float* base = scratch.Take(static_cast<size_t>(ex.workers) * kModeScratchFloats);
    auto task = [&](int k, int wk) {
      Mode(w, tok, previous, k, out, Scratch(base + static_cast<size_t>(wk) * kModeScratchFloats, kModeScratchFloats),
           ex.Serial(wk), all_tokens);
    };
    ex.For(kK, task);
  }

  // Mode k's set; serial on `ex`.
  static void Mode(const SharpWeights& w, const SceneTokens<Cfg>& tok, const float* previous, int k,
                   TargetSets<Cfg>* out, Scratch scratch, const Exec& exec, bool all_tokens) {
    ops::GemmScratch* gs = exec.gemm;
    const int n = tok.count();
    Scratch keep = scratch;
    float* e_in = keep.Take(kD);      // endpoint (2 values) padded
    float* center_hidden = keep.Take(kD);
    float* center = keep.Take(kD);
    {
      const float* pk = previous + static_cast<size_t>(k) * kTf * 2;
      const float ex = pk[2 * kOffset], ey = pk[2 * kOffset + 1];
      const float bx = pk[2 * (kOffset - kHeadingLag)], by = pk[2 * (kOffset - kHeadingLag) + 1];
      const float heading = ops::Atan2F(ey - by, ex - bx);
      float* feat = &out->feat[k][0][0];
      int count = 0;
      {
        Scratch s = keep.Rest();
        float* geo = s.Take(static_cast<size_t>(kS) * 4);
        float* hidden = s.Take(static_cast<size_t>(kS) * kD);
        for (int i = 0; i < n; ++i) {
          const float rx = tok.center[i][0] - ex;
          const float ry = tok.center[i][1] - ey;
          const float dist = std::sqrt(rx * rx + ry * ry);
          if (!all_tokens && i != 0 && dist > Cfg::kTargetRadius) continue;
          out->member[k][count] = static_cast<int16_t>(i);
          PoseFeatures(rx, ry, tok.angle[i] - heading, geo + 4 * count);
          ++count;
        }
        if (k == 0) {
          std::memset(feat, 0, sizeof(float) * static_cast<size_t>(count) * kD);
        } else {
          TwoLayerGelu(w.target_pos_embed, geo, count, feat, kD, hidden, gs);
          for (int j = 0; j < count; ++j) {
            const float* t = tok.embed[out->member[k][j]];
            float* f = feat + static_cast<size_t>(j) * kD;
            for (int i = 0; i < kD; ++i) f[i] = t[i] + f[i];
          }
        }
      }
      out->count[k] = count;
      const int rows = k == 0 ? 1 : count;  // mode 0: all rows equal (see above)
      for (int i_blk = 0; i_blk < Cfg::kTargetDepth; ++i_blk) {
        const TransformerBlockWeights& blk = w.target_blocks[i_blk];
        SelfAttentionBlock(blk, kDims, feat, 1, rows, nullptr, keep.Rest(), exec);
      }
      ops::LayerNorm(feat, kD, rows, kD, w.target_norm.weight, w.target_norm.bias, feat, kD);
      for (int j = rows; j < count; ++j) std::memcpy(feat + static_cast<size_t>(j) * kD, feat, sizeof(float) * kD);
      e_in[0] = ex;
      e_in[1] = ey;
      TwoLayerGelu(w.target_center_embed, e_in, 1, center, kD, center_hidden, gs);
      for (int j = 0; j < count; ++j) {
        float* f = feat + static_cast<size_t>(j) * kD;
        for (int i = 0; i < kD; ++i) f[i] = f[i] + center[i];
      }
    }
  }
};

}  // namespace sharp::model
