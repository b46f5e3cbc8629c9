// Agent encoder: per-agent temporal self-attention over the T_h history
// steps, then a max over time.
//
// Input per step (AV2): [dx, dy, dspeed, valid, t] with t = 0..T_h-1 appended
// as the model does; h_proj; 4 pre-norm blocks (`h_embed`) with invalid steps
// masked as keys; max over ALL steps (outputs at invalid steps included, as
// the official torch.max); no LayerNorm afterwards. Only agents that are
// key-valid are encoded (the caller passes their rows); the official model
// leaves the others zero.
//
// Agents are processed kChunk at a time (kChunk * T_h token rows per GEMM),
// which bounds the scratch and keeps the working set in cache. Agents are
// independent, so chunks are independent tasks (the engine runs them on its
// workers, next to the lane encoder's); the chunking never changes a result.
#pragma once

#include <cstdint>

#include "sharp/model/chunked_forward.h"
#include "sharp/model/model_io.h"
#include "sharp/model/scratch.h"
#include "sharp/model/transformer_blocks.h"
#include "sharp/model/weights.h"

namespace sharp::model {

template <class Cfg>
class AgentEncoder {
 public:
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kT = Cfg::kHistorySteps;
  static constexpr int kF = Cfg::kHistFeatures;
  // 18 agents: 18 T_h token rows (180 on AV2), a multiple of the 6-row GEMM tile (16 left a narrow tile).
  static constexpr int kChunk = Cfg::kMaxAgents < 18 ? Cfg::kMaxAgents : 18;
  static constexpr int kRows = kChunk * kT;
  static constexpr BlockDims kDims{Cfg::kEmbedDim, Cfg::kNumHeads, Cfg::kMlpHidden};
  // Scratch of one chunk (one task).
  static constexpr size_t kChunkScratchFloats = Pad16(static_cast<size_t>(kRows) * kF) +
                                                Pad16(static_cast<size_t>(kRows) * kD) +
                                                SelfAttentionBlockScratchFloats(kRows, kT, kDims, 1);
  static constexpr size_t ScratchFloats(int workers) { return static_cast<size_t>(workers) * kChunkScratchFloats; }
  static_assert(kF == (Cfg::kHasSpeedFeature ? 5 : 4), "history features: dx, dy, (dspeed,) valid, t");

  static int Chunks(int n) { return (n + kChunk - 1) / kChunk; }

  // out[i * kD ..] = encoding of agent row rows[i], for i < n.
  static void Forward(const SharpWeights& w, const ModelInput<Cfg>& in, const int16_t* rows, int n, float* out,
                      Scratch scratch, const Exec& ex) {
    ForwardByChunks<AgentEncoder<Cfg>, Cfg>(w, in, rows, n, out, scratch, ex);
  }

  // Agents [chunk * kChunk, ...) of the n rows; serial on `ex`.
  static void Chunk(const SharpWeights& w, const ModelInput<Cfg>& in, const int16_t* rows, int n, int chunk,
                    float* out, Scratch scratch, const Exec& ex) {
    {
      const int a0 = chunk * kChunk;
      const int na = n - a0 < kChunk ? n - a0 : kChunk;
      Scratch s = scratch;
      float* feat = s.Take(static_cast<size_t>(kRows) * kF);
      float* x = s.Take(static_cast<size_t>(kRows) * kD);
      uint8_t padding[size_t{kRows}];
      for (int a = 0; a < na; ++a) {
        const int r = rows[a0 + a];
        for (int t = 0; t < kT; ++t) {
          float* f = feat + (a * kT + t) * kF;
          const bool valid = in.x_valid_mask[r][t];
          f[0] = in.x_positions_diff[r][t][0];
          f[1] = in.x_positions_diff[r][t][1];
          int c = 2;
          if (Cfg::kHasSpeedFeature) f[c++] = in.x_velocity_diff[r][t];  // AV2 only (sharp.py L126-142)
          f[c++] = valid ? 1.0f : 0.0f;
          f[c] = static_cast<float>(t);
          padding[a * kT + t] = valid ? 0 : 1;
        }
      }
      ops::Linear(w.h_proj, feat, kF, na * kT, x, kD, ex.gemm);
      for (int i = 0; i < Cfg::kEncoderDepth; ++i) {
        SelfAttentionBlock(w.h_embed[i], kDims, x, na, kT, padding, s.Rest(), ex);
      }
      for (int a = 0; a < na; ++a) {
        float* o = out + static_cast<size_t>(a0 + a) * kD;
        const float* xa = x + static_cast<size_t>(a) * kT * kD;
        for (int i = 0; i < kD; ++i) o[i] = xa[i];
        for (int t = 1; t < kT; ++t) {
          const float* xt = xa + static_cast<size_t>(t) * kD;
          for (int i = 0; i < kD; ++i) o[i] = xt[i] > o[i] ? xt[i] : o[i];
        }
      }
    }
  }
};

}  // namespace sharp::model
