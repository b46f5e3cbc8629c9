#include "support/fixture_blobs.h"

#include <cstdlib>
#include <cstring>
#include <map>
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

const platform::AlignedFile& FixtureFile(const char* name) {
  static std::map<std::string, platform::AlignedFile> files;
  auto it = files.find(name);
  if (it == files.end()) {
    it = files.try_emplace(name).first;
    const char* dir = std::getenv("SHARP_TESTDATA");
    if (dir != nullptr) platform::ReadFileAligned((std::string(dir) + "/" + name).c_str(), &it->second);
  }
  return it->second;
}

const WeightBlob* FixtureSingleFile(const char* name, const ModelConfig& config) {
  static std::map<std::string, WeightBlob> blobs;
  auto it = blobs.find(name);
  if (it == blobs.end()) {
    it = blobs.try_emplace(name).first;
    const platform::AlignedFile& f = FixtureFile(name);
    if (f.size() > 0) LoadWeightBlob(f.data(), f.size(), config, &it->second);
  }
  return it->second.loaded() ? &it->second : nullptr;
}

const PackedWeights* FixturePack(const char* name, const WeightBlob* blob) {
  static std::map<std::string, PackedWeights> packs;
  if (blob == nullptr) return nullptr;
  const std::string key = std::string(name) + "@" + std::to_string(reinterpret_cast<uintptr_t>(blob));
  auto it = packs.find(key);
  if (it == packs.end()) {
    it = packs.try_emplace(key).first;
    const platform::AlignedFile& f = FixtureFile(name);
    if (f.size() > 0) LoadPackedWeights(f.data(), f.size(), *blob, &it->second);
  }
  return it->second.loaded() ? &it->second : nullptr;
}

}  // namespace sharp::testing
