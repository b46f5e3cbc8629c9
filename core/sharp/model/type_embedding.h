// Token type embeddings: agents get actor_type_embed[x_attr[..., 2]] (combined
// type 0..actor_types-1, range-checked by Step), every lane gets the one
// lane_type_embed (lane attributes are unused by the model).
#pragma once

#include <cstdint>

#include "sharp/model/weights.h"

namespace sharp::model {

// token = encoded + the type's embedding (token may be encoded).
inline void AddActorTypeEmbedding(const SharpWeights& w, int dim, int32_t type, const float* encoded, float* token) {
  const float* e = w.actor_type_embed + static_cast<long>(type) * dim;
  for (int i = 0; i < dim; ++i) token[i] = encoded[i] + e[i];
}

inline void AddLaneTypeEmbedding(const SharpWeights& w, int dim, const float* encoded, float* token) {
  for (int i = 0; i < dim; ++i) token[i] = encoded[i] + w.lane_type_embed[i];
}

}  // namespace sharp::model
