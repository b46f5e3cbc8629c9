// The body of one kernel set: every op of kernel_table.h, compiled for the
// instructions the including kernels_<set>.cpp enabled, inside the namespace
// it opened. Textual inclusion instead of templates keeps the kernels as they
// read on their own; the per-set namespace keeps each set's inline functions
// and templates its own (no symbol is shared between sets).

#include "vec_math.inc"
#include "activation_kernels.inc"
#include "gemm_kernels.inc"
#include "layer_norm_kernels.inc"
#include "attention_short_kernels.inc"
#include "attention_key_major_kernels.inc"
#include "attention_kernels.inc"

extern const KernelTable kTable;
const KernelTable kTable = {
    SHARP_KSET_ID,
    SHARP_KSET_NAME,
    SHARP_KSET_FMA,
    &self::GemmNT,
    &self::GemmNN,
    &self::GemmPacked,
    &self::GeluInPlace,
    &self::ExpInPlace,
    &self::LayerNorm,
    &self::ProjectQueries,
    &self::ProjectKeysValues,
    &self::ProjectKeysOrValues,
    &self::ProjectQkv,
    &self::Attend,
    &self::AttendShortSequences,
    &self::AttendKeyMajor,
    &self::ProjectOutput,
    &self::MultiHeadAttention,
};
