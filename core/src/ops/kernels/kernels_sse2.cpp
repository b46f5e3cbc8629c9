// Kernel set kPortable: the library's baseline target (SSE2 on x86-64; the
// portable vector-extension code elsewhere). Multiply then add in the GEMMs.
#include "kernels_prologue.h"

#if defined(SHARP_KERNELS_HAVE_SSE2)

#define SHARP_KSET_ID KernelSet::kPortable
#if defined(__SSE2__)
#define SHARP_KSET_NAME "sse2"
#else
#define SHARP_KSET_NAME "generic"
#endif
#define SHARP_KSET_FMA false

// Calls between the set's ops are qualified with self:: (ADL would also find the public ops).
namespace sharp::ops::kset_sse2 {
namespace self = ::sharp::ops::kset_sse2;
#include "kernel_set_body.inc"
}  // namespace sharp::ops::kset_sse2

#endif
