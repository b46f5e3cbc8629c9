#include "sharp_platform/log.h"

#include <cstdarg>
#include <cstdio>

namespace sharp::platform {

// NOLINTNEXTLINE(cert-dcl50-cpp): printf-style logging is the platform's API (-Wformat checks callers)
void Log(const char* format, ...) {
  va_list args;
  va_start(args, format);
  std::vfprintf(stderr, format, args);
  va_end(args);
  std::fputc('\n', stderr);
}

}  // namespace sharp::platform
