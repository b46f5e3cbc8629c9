// Everything a kernel set's body uses from outside, included by each
// kernels_<set>.cpp before it enables its instructions: functions defined in
// these headers keep the library's baseline target (they are shared between
// sets), and only what the body defines after the target switch is compiled
// for the set.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

#include "kernel_table.h"
#include "sharp/ops/activations.h"
#include "sharp/ops/attention.h"
#include "sharp/ops/float_math.h"
#include "sharp/ops/gemm.h"
#include "sharp/ops/layer_norm.h"
#include "sharp/ops/reduce.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>  // all intrinsics are declared whatever the command-line target (GCC >= 4.9, Clang)
#endif
#if defined(__aarch64__)
#include <arm_neon.h>  // Advanced SIMD: part of the base architecture, no target switch needed
#endif

// 16-float vector values cross no call between sets (inline code and the
// set's own functions only): GCC's note that their ABI depends on AVX-512
// concerns nothing here.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // GCC 12's AVX-512 headers (_mm512_undefined_ps)
#pragma GCC diagnostic ignored "-Wuninitialized"
#elif defined(__clang__)
#pragma clang diagnostic ignored "-Wpsabi"
#endif
