// Lane encoder: the mini-PointNet (lane_embedding.py) over the P = 20 points
// of each lane segment.
//
// Point input [x - cx, y - cy, valid]: an invalid point (zeroed by the
// preprocessing) becomes -center, and it is NOT masked out of either max.
//   f1 = conv3(ReLU(BN(conv0(p))))         per point, 256 channels
//   g  = max over points of f1
//   h  = ReLU(BN(conv0'([g, f1])))          second conv sees [global, per point]
//   out = max over points of conv3'(h)
// BatchNorms are folded into conv0/conv0' by the converter; two exact
// rewrites of conv0' (the global half once per lane, the per-point half
// folded with conv3) are described above the class. Lanes are independent:
// chunks of kChunk lanes are independent tasks, and the chunking never
// changes a result.
#pragma once

#include <cstdint>

#include "sharp/model/exec.h"
#include "sharp/model/model_io.h"
#include "sharp/model/scratch.h"
#include "sharp/model/weights.h"
#include "sharp/ops/linear.h"

namespace sharp::model {

// Exact rewrites (in real arithmetic; they change rounding):
//   * the global half of conv0' is the same for all points of a lane, so it is
//     computed once per lane (W[:, :256] g + b) and the per-point half is
//     added to it in the GEMM's epilogue (Epilogue::row_add: the lane's row
//     for its P point rows, no copy per point);
//   * the per-point half W[:, 256:] f1 = W[:, 256:] (W3 h1 + b3) is computed as
//     (W[:, 256:] W3) h1, with W[:, 256:] b3 added to the per-lane bias: conv3
//     and the per-point half of conv0' are two consecutive linear maps, and the
//     folded one reads the 128-wide h1 instead of the 256-wide f1 (a quarter of
//     the encoder's FLOPs). f1 is still computed for its max over points.
// The folded matrix depends on the weights only. It is recomputed at every
// step into the step's scratch (Fold: 16.8 MFLOP, 0.5 % of a step) instead of
// being kept from Init, so the engine holds no weight-derived copy.
template <class Cfg>
class LaneEncoder {
 public:
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kP = Cfg::kLanePoints;
  static constexpr int kC1 = 128;  // first_conv hidden
  static constexpr int kC2 = 256;  // first_conv output = half of second_conv input
  static constexpr int kC3 = 256;  // second_conv hidden
  // 15 lanes: 15 P point rows (300 on AV2), a multiple of the 6-row GEMM tile (16 left a narrow tile).
  static constexpr int kChunk = Cfg::kMaxLanes < 15 ? Cfg::kMaxLanes : 15;
  static constexpr int kRows = kChunk * kP;
  // Scratch of one chunk (one task).
  static constexpr size_t kChunkScratchFloats =
      Pad16(static_cast<size_t>(kRows) * 3) + Pad16(static_cast<size_t>(kRows) * kC1) +
      Pad16(static_cast<size_t>(kRows) * kC2) + Pad16(static_cast<size_t>(kRows) * kC3) +
      Pad16(static_cast<size_t>(kRows) * kD) + 2 * Pad16(static_cast<size_t>(kChunk) * kC2);
  // The folded weights of a step (Fold), shared by all chunks: the packed
  // [kC3 x kC1] matrix W[:, 256:] W3, then the per-lane bias b + W[:, 256:] b3.
  static constexpr size_t kFoldFloats = Pad16(ops::PackedWeightFloats(kC3, kC1)) + Pad16(kC3);
  // Fold's temporary (the unpacked product; for weights with panels only, W3
  // and a panel of W's rows unpacked beside it); it may overlap the chunks' scratch.
  static constexpr size_t kFoldTempFloats =
      static_cast<size_t>(kC3) * kC1 + static_cast<size_t>(kC2) * kC1 + static_cast<size_t>(ops::kGemmPanel) * kC2;
  static constexpr size_t ScratchFloats(int workers) {
    return kFoldFloats + MaxOf(static_cast<size_t>(workers) * kChunkScratchFloats, kFoldTempFloats);
  }

  static int Chunks(int n) { return (n + kChunk - 1) / kChunk; }

  // fold[kFoldFloats] <- the folded weights; temp[kFoldTempFloats] is clobbered.
  // Run once per step before any chunk (serial: 0.1 ms).
  static void Fold(const LaneEncoderWeights& lw, float* fold, float* temp, ops::GemmScratch* gs) {
    FoldProduct(lw, temp, gs);
    ops::PackWeights(kC3, kC1, temp, kC1, fold);
    // bias' = W[:, 256:] b3 + b
    ops::Epilogue ep;
    ep.bias = lw.second0.bias;
    float* bias = fold + Pad16(ops::PackedWeightFloats(kC3, kC1));
    if (lw.second0.packed != nullptr) {
      const ops::PackedView second0 = ops::PackedRows(lw.second0.packed, 2 * kC2, 0);
      ops::GemmPacked(1, kC3, kC2, lw.first3.bias, kC2, ops::PackedColumns(second0, kC2), bias, kC3, ep);
    } else {
      ops::GemmNT(1, kC3, kC2, lw.first3.bias, kC2, lw.second0.weight + kC2, 2 * kC2, bias, kC3, ep, gs);
    }
  }

  // temp [kC3 x kC1] = W[:, 256:] [kC3 x kC2] * W3 [kC2 x kC1]. Weights with
  // panels only (the single-file panel form) have no torch-layout copy of W
  // and W3: they are unpacked into the temporary first, W a panel of rows at a
  // time. The same operands and the same chain per element: the same bits.
  static void FoldProduct(const LaneEncoderWeights& lw, float* temp, ops::GemmScratch* gs) {
    const ops::Epilogue plain;
    if (lw.second0.weight != nullptr && lw.first3.weight != nullptr) {
      ops::GemmNN(kC3, kC1, kC2, lw.second0.weight + kC2, 2 * kC2, lw.first3.weight, kC1, temp, kC1, plain, gs);
      return;
    }
    float* w3 = temp + static_cast<size_t>(kC3) * kC1;
    float* w0 = w3 + static_cast<size_t>(kC2) * kC1;
    ops::UnpackWeights(kC2, kC1, ops::PackedRows(lw.first3.packed, kC1, 0), w3, kC1);
    static_assert(kC3 % ops::kGemmPanel == 0, "whole panels of W's rows");
    for (int r0 = 0; r0 < kC3; r0 += ops::kGemmPanel) {
      const ops::PackedView rows = ops::PackedColumns(ops::PackedRows(lw.second0.packed, 2 * kC2, r0), kC2);
      ops::UnpackWeights(ops::kGemmPanel, kC2, rows, w0, kC2);
      ops::GemmNN(ops::kGemmPanel, kC1, kC2, w0, kC2, w3, kC1, temp + static_cast<size_t>(r0) * kC1, kC1, plain, gs);
    }
  }

  // out[i * kD ..] = encoding of lane row rows[i], for i < n.
  static void Forward(const SharpWeights& w, const ModelInput<Cfg>& in, const int16_t* rows, int n, float* out,
                      Scratch scratch, const Exec& ex) {
    float* fold = scratch.Take(kFoldFloats);
    Scratch rest = scratch.Rest();
    Fold(w.lane_embed, fold, rest.base(), ex.gemm);
    constexpr size_t kSlice = kChunkScratchFloats;
    float* base = rest.Take(static_cast<size_t>(ex.workers) * kSlice);
    auto task = [&](int c, int wk) {
      Chunk(w, in, rows, n, c, fold, out, Scratch(base + wk * kSlice, kSlice), ex.Serial(wk));
    };
    ex.For(Chunks(n), task);
  }

  // Lanes [chunk * kChunk, ...) of the n rows with the step's folded weights; serial on `ex`.
  static void Chunk(const SharpWeights& w, const ModelInput<Cfg>& in, const int16_t* rows, int n, int chunk,
                    const float* fold, float* out, Scratch scratch, const Exec& ex) {
    const LaneEncoderWeights& lw = w.lane_embed;
    ops::GemmScratch* gs = ex.gemm;
    {
      const int l0 = chunk * kChunk;
      const int nl = n - l0 < kChunk ? n - l0 : kChunk;
      const int np = nl * kP;
      Scratch s = scratch;
      float* feat = s.Take(static_cast<size_t>(kRows) * 3);
      float* h1 = s.Take(static_cast<size_t>(kRows) * kC1);
      float* f1 = s.Take(static_cast<size_t>(kRows) * kC2);
      float* h2 = s.Take(static_cast<size_t>(kRows) * kC3);
      float* f2 = s.Take(static_cast<size_t>(kRows) * kD);
      float* g = s.Take(static_cast<size_t>(kChunk) * kC2);
      float* gp = s.Take(static_cast<size_t>(kChunk) * kC2);
      for (int l = 0; l < nl; ++l) {
        const int r = rows[l0 + l];
        const float cx = in.lane_centers[r][0], cy = in.lane_centers[r][1];
        for (int p = 0; p < kP; ++p) {
          float* f = feat + (l * kP + p) * 3;
          f[0] = in.lane_positions[r][p][0] - cx;
          f[1] = in.lane_positions[r][p][1] - cy;
          f[2] = in.lane_valid_mask[r][p] ? 1.0f : 0.0f;
        }
      }
      ops::Linear(lw.first0, feat, 3, np, h1, kC1, gs, ops::Activation::kRelu);
      ops::Linear(lw.first3, h1, kC1, np, f1, kC2, gs);
      MaxOverPoints(f1, nl, kC2, g);
      // Global half of second_conv.0, once per lane (with the folded bias).
      ops::Epilogue ep;
      ep.bias = fold + Pad16(ops::PackedWeightFloats(kC3, kC1));
      const bool packed = lw.second0.packed != nullptr;
      const ops::PackedView second0 = ops::PackedRows(lw.second0.packed, 2 * kC2, 0);
      if (packed) {
        ops::GemmPacked(nl, kC3, kC2, g, kC2, second0, gp, kC3, ep);
      } else {
        ops::GemmNT(nl, kC3, kC2, g, kC2, lw.second0.weight, 2 * kC2, gp, kC3, ep, gs);
      }
      // Per-point half through the folded matrix (from h1), plus the lane's
      // global half (gp row l for its kP point rows), then ReLU.
      ops::Epilogue acc;
      acc.row_add = gp;
      acc.row_add_ld = kC3;
      acc.row_add_every = kP;
      acc.act = ops::Activation::kRelu;
      ops::GemmPacked(np, kC3, kC1, h1, kC1, ops::PackedRows(fold, kC1, 0), h2, kC3, acc);
      ops::Linear(lw.second3, h2, kC3, np, f2, kD, gs);
      MaxOverPoints(f2, nl, kD, out + static_cast<size_t>(l0) * kD);
    }
  }

 private:
  static void MaxOverPoints(const float* x, int lanes, int width, float* out) {
    for (int l = 0; l < lanes; ++l) {
      float* o = out + static_cast<size_t>(l) * static_cast<size_t>(width);
      const float* xl = x + static_cast<size_t>(l) * kP * static_cast<size_t>(width);
      for (int i = 0; i < width; ++i) o[i] = xl[i];
      for (int p = 1; p < kP; ++p) {
        const float* xp = xl + static_cast<size_t>(p) * static_cast<size_t>(width);
        for (int i = 0; i < width; ++i) o[i] = xp[i] > o[i] ? xp[i] : o[i];
      }
    }
  }
};

}  // namespace sharp::model
