#include "common/tool_files.h"

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "sharp/blob/blob_loader.h"
#include "sharp/status.h"

namespace sharp::tools {

bool ReadBlobFlags(const sharp::platform::AlignedFile& file, BlobFlags* flags, std::string* error) {
  sharp::BlobView view;
  const sharp::Status st = sharp::InspectWeightBlob(file.data(), file.size(), &view);
  if (!sharp::Ok(st)) {
    *error = std::string("weight blob rejected: ") + sharp::StatusName(st);
    return false;
  }
  flags->producer = view.header().producer;
  bool have_biased = false;
  flags->multi_agent = false;  // blobs written before the variant key are single-agent
  for (uint32_t i = 0; i < view.header().config_count; ++i) {
    sharp::BlobConfigEntryInfo e;
    if (!sharp::Ok(view.ConfigEntry(i, &e))) continue;
    if (std::strcmp(e.key, "biased_interaction") == 0) {
      flags->biased_interaction = e.int_value != 0;
      have_biased = true;
    } else if (std::strcmp(e.key, "multi_agent") == 0) {
      flags->multi_agent = e.int_value != 0;
    } else if (std::strcmp(e.key, "preset") == 0) {
      flags->preset = e.string_value;
    }
  }
  if (have_biased) return true;
  *error = "weight blob has no biased_interaction config entry";
  return false;
}

bool MakeDir(const std::string& path, std::string* error) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec || !std::filesystem::is_directory(path, ec)) {
    *error = path + ": cannot create directory";
    return false;
  }
  return true;
}

}  // namespace sharp::tools
