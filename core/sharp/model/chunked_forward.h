// The encoders' driver when one runs alone (AgentEncoder::Forward, as the
// block benchmarks call it): rows (agents or
// lanes) in chunks of Encoder::kChunk, each chunk an independent task on the
// workers with the worker's own slice of the scratch. A step does not come
// through here: SharpModel::Encode puts both encoders' chunks and the
// positional embedding into one task set, so that the two workers stay busy
// across the encoders. Chunks never share data, so how they are spread over
// workers never changes a result.
#pragma once

#include <cstddef>
#include <cstdint>

#include "sharp/model/exec.h"
#include "sharp/model/model_io.h"
#include "sharp/model/scratch.h"
#include "sharp/model/weights.h"

namespace sharp::model {

// Encoder provides kChunkScratchFloats, Chunks(n) and
// Chunk(w, in, rows, n, chunk, out, scratch, serial_exec).
template <class Encoder, class Cfg>
void ForwardByChunks(const SharpWeights& w, const ModelInput<Cfg>& in, const int16_t* rows, int n, float* out,
                     Scratch scratch, const Exec& ex) {
  constexpr size_t kSlice = Encoder::kChunkScratchFloats;
  float* base = scratch.Take(static_cast<size_t>(ex.workers) * kSlice);
  auto task = [&](int c, int wk) {
    Encoder::Chunk(w, in, rows, n, c, out, Scratch(base + wk * kSlice, kSlice), ex.Serial(wk));
  };
  ex.For(Encoder::Chunks(n), task);
}

}  // namespace sharp::model
