// sharp_wcet's CSV (the format docs/wcet.md fixes; codegen/sharp-wcet-report
// reads it): `# key: value` header lines, then the column line
//   sample,kind,block,row,stream,worker,wall_ns,cpu_ns,cycles,status
// then per measured step one `step` row followed by one `block` row per
// timed block of that step, in the order the blocks began.
#pragma once

#include <string>
#include <vector>

#include "environment.h"

namespace sharp::wcet {

struct HeaderLine {
  std::string key;
  std::string value;
};

// The header lines of a finished run (blocks: its paired blocks).
std::vector<HeaderLine> MakeHeader(const Environment& env, const Measurement& m, size_t blocks, size_t unpaired);

// false with *error set when the file cannot be written.
bool WriteCsv(const std::string& path, const std::vector<HeaderLine>& header, const Measurement& m,
              const std::vector<BlockTime>& blocks, bool cycles, std::string* error);

}  // namespace sharp::wcet
