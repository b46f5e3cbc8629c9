// Token type embeddings: agents get actor_type_embed[x_attr[..., 2]] (combined
// type 0..actor_types-1, range-checked by Step), every lane gets the one
// lane_type_embed (lane attributes are unused by the model).
#pragma once

#include <cstdint>

#include "sharp/model/weights.h"

namespace sharp::model {

inline void AddActorTypeEmbedding(const SharpWeights& w, int dim, int32_t type, float* token) {
  const float* e = w.actor_type_embed + static_cast<long>(type) * dim;
  for (int i = 0; i < dim; ++i) token[i] = token[i] + e[i];
}

inline void AddLaneTypeEmbedding(const SharpWeights& w, int dim, float* token) {
  for (int i = 0; i < dim; ++i) token[i] = token[i] + w.lane_type_embed[i];
}

}  // namespace sharp::model
