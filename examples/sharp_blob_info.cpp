// sharp_blob_info BLOB: validate a weight blob and print its summary.
//
// Checks the container (magic, version, CRC, tables), prints the header, the
// model configuration and the tensor table, then validates the blob against
// each engine configuration compiled into this library. Exit status 0 when
// the blob matches one of them, 1 otherwise, 2 on usage or I/O errors.
#include <cinttypes>
#include <cstdio>
#include <cstring>

#include "sharp/blob/blob_loader.h"
#include "sharp/model_config.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"

namespace {

void PrintConfig(const sharp::BlobView& view) {
  std::printf("model configuration (%u keys):\n", view.header().config_count);
  for (uint32_t i = 0; i < view.header().config_count; ++i) {
    sharp::BlobConfigEntryInfo e;
    if (view.ConfigEntry(i, &e) != sharp::Status::kOk) continue;
    switch (static_cast<sharp::blob::ConfigType>(e.type)) {
      case sharp::blob::ConfigType::kInt:
        std::printf("  %-20s %" PRId64 "\n", e.key, e.int_value);
        break;
      case sharp::blob::ConfigType::kFloat:
        std::printf("  %-20s %g\n", e.key, e.float_value);
        break;
      case sharp::blob::ConfigType::kString:
        std::printf("  %-20s %s\n", e.key, e.string_value);
        break;
      default:
        std::printf("  %-20s (type %u)\n", e.key, e.type);
    }
  }
}

// "multi-agent" / "single-agent" from the blob's `multi_agent` key (what the
// loader's variant check reads), or a note when the key is absent or mistyped.
const char* Variant(const sharp::BlobView& view) {
  for (uint32_t i = 0; i < view.header().config_count; ++i) {
    sharp::BlobConfigEntryInfo e;
    if (view.ConfigEntry(i, &e) != sharp::Status::kOk || std::strcmp(e.key, "multi_agent") != 0) continue;
    if (e.type != static_cast<uint32_t>(sharp::blob::ConfigType::kInt)) return "unknown (multi_agent not an int)";
    return e.int_value != 0 ? "multi-agent" : "single-agent";
  }
  return "unknown (no multi_agent key)";
}

// Prints the first and last few tensors and returns the element count.
uint64_t PrintTensors(const sharp::BlobView& view) {
  const uint32_t n = view.header().tensor_count;
  uint64_t elements = 0;
  std::printf("tensors (%u):\n", n);
  for (uint32_t i = 0; i < n; ++i) {
    sharp::BlobTensorEntryInfo t;
    if (view.TensorEntry(i, &t) != sharp::Status::kOk) {
      std::printf("  #%u: malformed entry\n", i);
      continue;
    }
    elements += t.nbytes / 4;
    if (i < 6 || i + 3 >= n) {
      char shape[64] = "";
      for (uint32_t d = 0; d < t.ndim; ++d) {
        const size_t len = std::strlen(shape);
        std::snprintf(shape + len, sizeof shape - len, d ? "x%u" : "%u", t.dims[d]);
      }
      std::printf("  %-48s [%s] @%" PRIu64 "\n", t.name, t.ndim ? shape : "scalar", t.offset);
    } else if (i == 6) {
      std::printf("  ... %u more ...\n", n - 9);
    }
  }
  return elements;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: sharp_blob_info BLOB\n");
    return 2;
  }
  sharp::platform::AlignedFile file;
  if (!sharp::platform::ReadFileAligned(argv[1], &file)) {
    std::fprintf(stderr, "sharp_blob_info: cannot read %s\n", argv[1]);
    return 2;
  }
  sharp::BlobView view;
  const sharp::Status inspected = sharp::InspectWeightBlob(file.data(), file.size(), &view);
  if (inspected != sharp::Status::kOk) {
    std::printf("%s: rejected: %s\n", argv[1], sharp::StatusName(inspected));
    return 1;
  }
  const sharp::BlobHeaderInfo& h = view.header();
  std::printf("%s: SHARP weight blob v%u, %" PRIu64 " bytes, producer \"%s\", CRC-32 %08x ok\n", argv[1],
              h.version, h.file_size, h.producer, h.crc32);
  std::printf("variant: %s\n", Variant(view));
  if (h.panel != 0) {
    std::printf("form: single-file panel form (GEMM weights as panels of %u columns)\n", h.panel);
  } else {
    std::printf("form: plain blob\n");
  }
  PrintConfig(view);
  const uint64_t elements = PrintTensors(view);
  std::printf("%" PRIu64 " float32 values stored (%.1f MiB of weights)\n", elements,
              static_cast<double>(elements) * 4.0 / (1024.0 * 1024.0));

  struct Candidate {
    const char* name;
    const sharp::ModelConfig* config;
  };
  const Candidate candidates[] = {
      {"AV2 single-agent, biased interaction", &sharp::kAv2ModelConfig},
      {"AV2 single-agent, unbiased interaction", &sharp::kAv2UnbiasedModelConfig},
      {"AV2 multi-agent, biased interaction", &sharp::kAv2MaModelConfig},
      {"AV2 multi-agent, unbiased interaction", &sharp::kAv2MaUnbiasedModelConfig}};
  int matched = 0;
  for (const Candidate& c : candidates) {
    static sharp::WeightBlob weights;  // fixed size; static like an engine would hold it
    const sharp::Status s = sharp::LoadWeightBlob(file.data(), file.size(), *c.config, &weights);
    std::printf("against compiled config \"%s\": %s\n", c.name, sharp::StatusName(s));
    if (s == sharp::Status::kOk) ++matched;
  }
  return matched > 0 ? 0 : 1;
}
