// Monotonic clock: the only time source of the library and its tools.
#pragma once

#include <cstdint>

namespace sharp::platform {

// Nanoseconds since an arbitrary fixed point; never goes backwards.
uint64_t MonotonicNanos();

}  // namespace sharp::platform
