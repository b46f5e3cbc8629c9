// Logging seam (TFLM's DebugLog): a port replaces this file's implementation.
#pragma once

namespace sharp::platform {

// printf-style line to the platform's log (stderr on POSIX); adds the newline.
void Log(const char* format, ...) __attribute__((format(printf, 1, 2)));

}  // namespace sharp::platform
