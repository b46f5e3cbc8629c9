#include "sharp/build_fingerprint.h"

namespace sharp {

// This file is compiled with the library's flags: the reference Init compares with.
uint32_t LibraryBuildFingerprint() { return ThisBuildFingerprint(); }

}  // namespace sharp
