// File helpers shared by the host tools (sharp_replay, sharp_tensor_replay).
#pragma once

#include <string>

#include "sharp_platform/file.h"

namespace sharp::tools {

// What a tool needs to know of a weight blob before choosing the engine
// configuration: read after the container checks (InspectWeightBlob).
struct BlobFlags {
  bool biased_interaction = true;
  bool multi_agent = false;  // config key multi_agent (absent: single-agent)
  std::string preset = "av2";  // config key preset (av2, av1, nus, custom)
  std::string producer;
};

// false with *error set when the blob is rejected or has no
// biased_interaction config entry.
bool ReadBlobFlags(const sharp::platform::AlignedFile& file, BlobFlags* flags, std::string* error);

// Creates `path` and its parents; false with *error set if it is not a directory afterwards.
bool MakeDir(const std::string& path, std::string* error);

}  // namespace sharp::tools
