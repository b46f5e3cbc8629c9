// The ops of one kernel set as a table of entry points (internal to the
// library). Each compiled set defines its table in kernels_<set>.cpp; the
// public ops (core/src/ops/kernel_dispatch.cpp) call through the active one.
#pragma once

#include <cstdint>

#include "sharp/ops/attention.h"
#include "sharp/ops/gemm.h"
#include "sharp/ops/kernel_set.h"

namespace sharp::ops {

struct KernelTable {
  KernelSet set;
  const char* name;
  bool fused_multiply_add;
  void (*gemm_nt)(int, int, int, const float*, int, const float*, int, float*, int, const Epilogue&, GemmScratch*);
  void (*gemm_nn)(int, int, int, const float*, int, const float*, int, float*, int, const Epilogue&, GemmScratch*);
  void (*gemm_packed)(int, int, int, const float*, int, const PackedView&, float*, int, const Epilogue&);
  void (*gelu_in_place)(float*, int);
  void (*exp_in_place)(float*, int);
  void (*layer_norm)(const float*, int, int, int, const float*, const float*, float*, int, float);
  void (*project_queries)(const MhaWeights&, int, int, const float*, int, int, float*, int, GemmScratch*);
  void (*project_keys_values)(const MhaWeights&, int, const float*, int, int, float*, int, GemmScratch*);
  void (*project_keys_or_values)(const MhaWeights&, int, int, const float*, int, int, float*, int, GemmScratch*);
  void (*project_qkv)(const MhaWeights&, int, int, const float*, int, int, float*, int, GemmScratch*);
  void (*attend)(const AttendArgs&, float*, GemmScratch*);
  bool (*attend_short_sequences)(const AttendArgs&);
  bool (*attend_key_major)(const AttendArgs&, float*);
  void (*project_output)(const MhaWeights&, int, const float*, int, int, float*, int, bool, GemmScratch*);
  void (*multi_head_attention)(const MhaWeights&, const MhaShape&, const float*, int, const float*, int,
                               const float*, int, const uint8_t*, const float*, int, float*, int, bool, float*,
                               GemmScratch*);
};

// The tables of the sets this library compiled (SHARP_KERNELS_HAVE_*).
namespace kset_sse2 {
extern const KernelTable kTable;
}
namespace kset_avx2 {
extern const KernelTable kTable;
}
namespace kset_avx512 {
extern const KernelTable kTable;
}
namespace kset_neon {
extern const KernelTable kTable;
}

}  // namespace sharp::ops
