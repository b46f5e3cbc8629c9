// sharp_npy_tool: inspect or re-write .npy files with the tools' reader/writer
// (used by tests/python/test_tensor_replay_cli.py for round trips).
//
//   sharp_npy_tool info FILE.npy        prints "<descr> <shape> fnv1a64=<hex of the data bytes>"
//   sharp_npy_tool copy IN.npy OUT.npy  reads IN and writes it again (same dtype and shape)
//
// Exit status 0 on success, 1 with a message on stderr for a bad file, 2 for bad usage.
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <string>

#include "common/npy.h"

namespace {

int Usage() {
  std::fprintf(stderr,
               "usage: sharp_npy_tool info FILE.npy\n"
               "       sharp_npy_tool copy IN.npy OUT.npy\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace sharp::tools;
  if (argc < 3) return Usage();
  const std::string cmd = argv[1];
  if ((cmd == "info" && argc != 3) || (cmd == "copy" && argc != 4) || (cmd != "info" && cmd != "copy")) {
    return Usage();
  }
  NpyArray a;
  std::string error;
  if (!ReadNpy(argv[2], &a, &error)) {
    std::fprintf(stderr, "sharp_npy_tool: error: %s\n", error.c_str());
    return 1;
  }
  if (cmd == "info") {
    std::printf("%s %s fnv1a64=%016" PRIx64 "\n", NpyDescr(a.dtype), a.ShapeString().c_str(),
                Fnv1a64(a.data.data(), a.data.size()));
    return 0;
  }
  if (!WriteNpy(argv[3], a, &error)) {
    std::fprintf(stderr, "sharp_npy_tool: error: %s\n", error.c_str());
    return 1;
  }
  return 0;
}
