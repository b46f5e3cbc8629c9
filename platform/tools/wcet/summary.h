// The short report sharp_wcet prints after a run: per-step wall and CPU
// time (median, p99, max) and the slowest block kinds (max per occurrence).
#pragma once

#include <cstdio>
#include <vector>

#include "environment.h"

namespace sharp::wcet {

void PrintSummary(std::FILE* f, const Measurement& m, const std::vector<BlockTime>& blocks);

}  // namespace sharp::wcet
