#include "sharp_platform/kernel_env.h"

#include <cstdlib>
#include <cstring>

#include "sharp/ops/kernel_set.h"

namespace sharp::platform {

bool UseKernelSetFromEnvironment() {
  const char* v = std::getenv("SHARP_KERNELS");
  if (v == nullptr || *v == '\0' || std::strcmp(v, "auto") == 0) return true;
  using sharp::ops::KernelSet;
  KernelSet set;
  if (std::strcmp(v, "sse2") == 0 || std::strcmp(v, "generic") == 0) {
    set = KernelSet::kPortable;
  } else if (std::strcmp(v, "avx2") == 0 || std::strcmp(v, "avx2-fma") == 0) {
    set = KernelSet::kAvx2Fma;
  } else if (std::strcmp(v, "avx512") == 0 || std::strcmp(v, "avx512-fma") == 0) {
    set = KernelSet::kAvx512Fma;
  } else if (std::strcmp(v, "neon") == 0 || std::strcmp(v, "neon-fma") == 0) {
    set = KernelSet::kNeonFma;
  } else {
    return false;
  }
  return sharp::ops::UseKernelSet(set);
}

}  // namespace sharp::platform
