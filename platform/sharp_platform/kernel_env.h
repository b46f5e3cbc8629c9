// The SHARP_KERNELS environment variable for tools and tests: forces the
// library's kernel set (sharp/ops/kernel_set.h) so that a run gives one set's
// bits on any machine that has it (e.g. SHARP_KERNELS=sse2 reproduces the
// portable golden hashes on an AVX-512 host).
#pragma once

namespace sharp::platform {

// Unset, empty or "auto": nothing changes, returns true. "sse2", "avx2",
// "avx512", "neon" (or the set names "generic", "avx2-fma", "avx512-fma",
// "neon-fma"): that set, returns
// false when the build or the CPU does not have it (the choice is unchanged).
bool UseKernelSetFromEnvironment();

}  // namespace sharp::platform
