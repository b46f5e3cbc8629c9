#include "options.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace sharp::wcet {
namespace {

void PrintUsage(std::FILE* f) {
  std::fprintf(f,
               "usage: sharp_wcet --weights FILE [--pack FILE] --engine world|ma [--preset av2|av1|nus]\n"
               "                  --targets N --samples S --mode warm|cold [--warmup W] [--corunner]\n"
               "                  [--cpu C] [--rt] --csv OUT.csv\n"
               "  --engine world: WorldEngine of the preset (av2 = Av2WorldDefault; av1, nus: the\n"
               "                  preset's default capacities with 16 streams), N targets (1..16)\n"
               "  --engine ma:    MultiAgentWorldEngine<Av2MaDefault>, N rows (1..8), av2 only\n"
               "  --mode warm:    consecutive steps; cold: caches evicted before every step\n"
               "  --warmup W:     unmeasured steps first (default 2)\n"
               "  --corunner:     memory-bandwidth co-runner on the other CPUs (stress-ng or built-in)\n"
               "  --cpu C:        pin the measuring thread to CPU C; --rt: SCHED_FIFO where permitted\n"
               "exit: 0 every step and row kOk, 1 otherwise, 2 usage\n");
}

int Fail(const char* what, const char* arg) {
  std::fprintf(stderr, "sharp_wcet: %s%s%s\n", what, arg ? ": " : "", arg ? arg : "");
  PrintUsage(stderr);
  return 2;
}

// A whole decimal integer in [lo, hi].
bool ParseLong(const char* s, long lo, long hi, long* out) {
  char* end = nullptr;
  const long v = std::strtol(s, &end, 10);
  if (end == s || *end != '\0' || v < lo || v > hi) return false;
  *out = v;
  return true;
}

// Flags without a value; false if `a` is none of them.
bool ParseSwitch(const char* a, Options* o) {
  if (std::strcmp(a, "--corunner") == 0) o->corunner = true;
  else if (std::strcmp(a, "--rt") == 0) o->rt = true;
  else if (std::strcmp(a, "--profile-full-target-sets") == 0) o->full_target_sets = true;
  else return false;
  return true;
}

// Flags with a value; 0 ok, 1 not such a flag, 2 bad value.
int ParseValue(const char* a, const char* v, Options* o) {
  long n = 0;
  if (std::strcmp(a, "--weights") == 0) o->weights = v;
  else if (std::strcmp(a, "--pack") == 0) o->pack = v;
  else if (std::strcmp(a, "--engine") == 0) o->engine = v;
  else if (std::strcmp(a, "--preset") == 0) o->preset = v;
  else if (std::strcmp(a, "--csv") == 0) o->csv = v;
  else if (std::strcmp(a, "--mode") == 0) {
    if (std::strcmp(v, "warm") != 0 && std::strcmp(v, "cold") != 0) return 2;
    o->cold = std::strcmp(v, "cold") == 0;
  } else if (std::strcmp(a, "--targets") == 0) {
    if (!ParseLong(v, 1, 64, &n)) return 2;
    o->targets = static_cast<int>(n);
  } else if (std::strcmp(a, "--samples") == 0) {
    if (!ParseLong(v, 1, 10000000, &o->samples)) return 2;
  } else if (std::strcmp(a, "--warmup") == 0) {
    if (!ParseLong(v, 1, 1000000, &o->warmup)) return 2;
  } else if (std::strcmp(a, "--cpu") == 0) {
    if (!ParseLong(v, 0, 4095, &n)) return 2;
    o->cpu = static_cast<int>(n);
  } else {
    return 1;
  }
  return 0;
}

// The combinations the engines offer.
int Check(const Options& o, bool mode_given) {
  if (o.weights.empty()) return Fail("--weights is required", nullptr);
  if (o.csv.empty()) return Fail("--csv is required", nullptr);
  if (o.engine != "world" && o.engine != "ma") return Fail("--engine must be world or ma", nullptr);
  if (o.preset != "av2" && o.preset != "av1" && o.preset != "nus") return Fail("--preset must be av2, av1 or nus", nullptr);
  if (o.engine == "ma" && o.preset != "av2") return Fail("--engine ma exists for --preset av2 only", nullptr);
  if (o.targets == 0) return Fail("--targets is required", nullptr);
  if (o.samples == 0) return Fail("--samples is required", nullptr);
  if (!mode_given) return Fail("--mode is required", nullptr);
  return 0;
}

}  // namespace

int ParseOptions(int argc, char** argv, Options* o) {
  bool mode_given = false;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (std::strcmp(a, "-h") == 0 || std::strcmp(a, "--help") == 0) {
      PrintUsage(stdout);
      return 3;
    }
    if (ParseSwitch(a, o)) continue;
    if (i + 1 >= argc) return Fail(a[0] == '-' ? "missing value or unknown option" : "unexpected argument", a);
    const int r = ParseValue(a, argv[i + 1], o);
    if (r == 1) return Fail("unknown option", a);
    if (r == 2) return Fail("bad value", (std::string(a) + " " + argv[i + 1]).c_str());
    mode_given = mode_given || std::strcmp(a, "--mode") == 0;
    ++i;
  }
  return Check(*o, mode_given);
}

}  // namespace sharp::wcet
