#include "support/fixture_blobs.h"

#include <cstdlib>
#include <string>

#include "sharp/status.h"
#include "sharp_platform/file.h"

namespace sharp::testing {
namespace {

struct LoadedBlob {
  platform::AlignedFile file;
  WeightBlob blob;
  bool tried = false;
  bool ok = false;
};

const WeightBlob* LoadOnce(LoadedBlob* slot, const char* name, const ModelConfig& config) {
  if (!slot->tried) {
    slot->tried = true;
    const char* dir = std::getenv("SHARP_TESTDATA");
    if (dir != nullptr) {
      const std::string path = std::string(dir) + "/" + name;
      slot->ok = platform::ReadFileAligned(path.c_str(), &slot->file) &&
                 LoadWeightBlob(slot->file.data(), slot->file.size(), config, &slot->blob) == Status::kOk;
    }
  }
  return slot->ok ? &slot->blob : nullptr;
}

}  // namespace

const WeightBlob* BiasedFixtureBlob() {
  static LoadedBlob b;
  return LoadOnce(&b, "rt_seed1.bin", kAv2ModelConfig);
}

const WeightBlob* UnbiasedFixtureBlob() {
  static LoadedBlob b;
  return LoadOnce(&b, "rt_seed2_unbiased.bin", kAv2UnbiasedModelConfig);
}

}  // namespace sharp::testing
