// sharp_eval: deterministic replay of many scenarios, one golden manifest
// (docs/fleet_replay.md).
//
//   sharp_eval run --weights BLOB [--weights MA_BLOB] --out DIR [--shard I/N]
//                  [--last-time T] [--quiet | --progress] SCENARIO...
//   sharp_eval merge --out DIR RECORD_DIR...
//   sharp_eval check MANIFEST RECORD_DIR...
//
// run: replays every scenario of shard I of N (0 <= I < N; default 0/1) as
// sharp_replay does, with one single-agent and/or one multi-agent blob (the
// kind is read from each blob), and writes DIR/<scenario id>.json per scenario
// (eval_record.h). SCENARIO is a .scenario file, a directory (its *.scenario
// files) or @LIST (a file of paths, one per line, relative to the current
// directory). The list is sorted by file name (then path) and scenario k of
// it belongs to shard k mod N: a stable split, the same in every shard
// process. Prediction times 1 .. T s (default 10 single-agent, 5
// multi-agent, as sharp_replay). A progress line (scenarios done, rate, time
// left) goes to stderr: redrawn on a terminal, every 10 s otherwise, every
// scenario with --progress, never with --quiet.
//
// merge and check: eval_merge.h.
//
// Exit status: 0 success; 1 a scenario could not be replayed (its record
// says why) or bad input; 2 bad usage; check: 1 when any bits differ.
#include <unistd.h>

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <vector>

#include "common/eval_merge.h"
#include "common/eval_record.h"
#include "common/eval_replay.h"
#include "common/replay_common.h"
#include "common/scenario_file.h"
#include "common/tool_files.h"
#include "sharp_platform/clock.h"

namespace {

using namespace sharp::tools;

int Usage(const char* why) {
  if (why) std::fprintf(stderr, "sharp_eval: %s\n", why);
  std::fprintf(stderr,
               "usage: sharp_eval run --weights BLOB [--weights MA_BLOB] --out DIR [--shard I/N] [--last-time T]\n"
               "                      [--quiet | --progress] SCENARIO...   (files, directories, @LIST)\n"
               "       sharp_eval merge --out DIR RECORD_DIR...\n"
               "       sharp_eval check MANIFEST RECORD_DIR...\n");
  return 2;
}

struct RunOptions {
  std::vector<std::string> weights;
  std::string out;
  int shard = 0, shards = 1;
  int last_time = kReplayMaxTime;
  bool last_time_given = false;
  bool quiet = false, progress = false;
  std::vector<std::string> inputs;
};

bool ParseShard(const std::string& s, int* i, int* n) {
  const size_t slash = s.find('/');
  if (slash == std::string::npos) return false;
  char* e1 = nullptr;
  char* e2 = nullptr;
  const std::string a = s.substr(0, slash), b = s.substr(slash + 1);
  const long x = std::strtol(a.c_str(), &e1, 10), y = std::strtol(b.c_str(), &e2, 10);
  if (a.empty() || b.empty() || *e1 || *e2 || y < 1 || y > 100000 || x < 0 || x >= y) return false;
  *i = static_cast<int>(x);
  *n = static_cast<int>(y);
  return true;
}

bool ParseRun(int argc, char** argv, RunOptions* o, std::string* why) {
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) {
        *why = "missing value after " + a;
        return false;
      }
      *out = argv[++i];
      return true;
    };
    std::string v;
    if (a == "--weights") {
      if (!value(&v)) return false;
      o->weights.push_back(v);
    } else if (a == "--out") {
      if (!value(&o->out)) return false;
    } else if (a == "--shard") {
      if (!value(&v)) return false;
      if (!ParseShard(v, &o->shard, &o->shards)) {
        *why = "--shard takes I/N with 0 <= I < N";
        return false;
      }
    } else if (a == "--last-time") {
      if (!value(&v)) return false;
      char* end = nullptr;
      const long t = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end || t < 1 || t > kReplayMaxTime) {
        *why = "--last-time takes an integer 1.." + std::to_string(kReplayMaxTime);
        return false;
      }
      o->last_time = static_cast<int>(t);
      o->last_time_given = true;
    } else if (a == "--quiet") {
      o->quiet = true;
    } else if (a == "--progress") {
      o->progress = true;
    } else if (!a.empty() && a[0] == '-') {
      *why = "unknown option " + a;
      return false;
    } else {
      o->inputs.push_back(a);
    }
  }
  if (o->weights.empty() || o->weights.size() > 2) {
    *why = "run needs --weights BLOB (once, or twice: a single-agent and a multi-agent blob)";
    return false;
  }
  if (o->out.empty()) {
    *why = "run needs --out DIR";
    return false;
  }
  if (o->inputs.empty()) {
    *why = "run needs at least one SCENARIO (file, directory or @LIST)";
    return false;
  }
  return true;
}

bool ExpandInputs(const std::vector<std::string>& inputs, std::vector<std::string>* files, std::string* error) {
  namespace fs = std::filesystem;
  for (const std::string& in : inputs) {
    std::error_code ec;
    if (!in.empty() && in[0] == '@') {
      std::ifstream f(in.substr(1));
      if (!f) {
        *error = in.substr(1) + ": cannot read the list";
        return false;
      }
      std::string line;
      while (std::getline(f, line)) {
        while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
        if (!line.empty() && line[0] != '#') files->push_back(line);
      }
    } else if (fs::is_directory(in, ec)) {
      for (const auto& e : fs::directory_iterator(in, ec)) {
        if (e.path().extension() == ".scenario") files->push_back(e.path().string());
      }
      if (ec) {
        *error = in + ": cannot list (" + ec.message() + ")";
        return false;
      }
    } else {
      files->push_back(in);
    }
  }
  auto name = [](const std::string& p) { return fs::path(p).filename().string(); };
  std::sort(files->begin(), files->end(), [&](const std::string& a, const std::string& b) {
    const std::string na = name(a), nb = name(b);
    return na != nb ? na < nb : a < b;
  });
  files->erase(std::unique(files->begin(), files->end()), files->end());
  return true;
}

std::string RecordFileName(const std::string& id) {
  std::string s = id;
  for (char& c : s) {
    if (c == '/' || c == '\\') c = '_';
  }
  if (!s.empty() && s[0] == '.') s[0] = '_';
  return s + ".json";
}

// The progress line: scenarios done, rate, time left.
class Progress {
 public:
  Progress(const RunOptions& o, size_t total) : o_(o), total_(total), t0_(sharp::platform::MonotonicNanos()) {
    tty_ = isatty(2) != 0;
  }
  void Update(size_t done, bool final) {
    if (o_.quiet) return;
    const uint64_t now = sharp::platform::MonotonicNanos();
    const double since = static_cast<double>(now - last_) * 1e-9;
    const bool due = final || o_.progress || (tty_ ? since >= 0.5 : since >= 10.0);
    if (!due) return;
    last_ = now;
    const double el = static_cast<double>(now - t0_) * 1e-9;
    const double rate = el > 0 ? static_cast<double>(done) / el : 0.0;
    const double left = rate > 0 ? static_cast<double>(total_ - done) / rate : 0.0;
    std::fprintf(stderr, "%ssharp_eval: shard %d/%d: %zu/%zu scenarios, %.2f/s, %.0f s elapsed, %.0f s left%s",
                 tty_ && !o_.progress ? "\r" : "", o_.shard, o_.shards, done, total_, rate, el, left,
                 tty_ && !o_.progress && !final ? "" : "\n");
    std::fflush(stderr);
  }

 private:
  const RunOptions& o_;
  size_t total_;
  uint64_t t0_, last_ = 0;
  bool tty_;
};

int Run(int argc, char** argv) {
  RunOptions o;
  std::string why;
  if (!ParseRun(argc, argv, &o, &why)) return Usage(why.c_str());
  EvalBlob blobs[2];
  const EvalBlob* sa = nullptr;
  const EvalBlob* ma = nullptr;
  for (size_t i = 0; i < o.weights.size(); ++i) {
    if (!LoadEvalBlob(o.weights[i], &blobs[i], &why)) {
      std::fprintf(stderr, "sharp_eval: %s\n", why.c_str());
      return 1;
    }
    const EvalBlob*& slot = blobs[i].multi_agent ? ma : sa;
    if (slot) {
      std::fprintf(stderr, "sharp_eval: two %s blobs given\n", blobs[i].multi_agent ? "multi-agent" : "single-agent");
      return 2;
    }
    slot = &blobs[i];
  }
  ScenarioEvaluator ev;
  if (!ev.Init(sa, ma, &why)) {
    std::fprintf(stderr, "sharp_eval: %s\n", why.c_str());
    return 1;
  }
  std::vector<std::string> all, mine;
  if (!ExpandInputs(o.inputs, &all, &why)) {
    std::fprintf(stderr, "sharp_eval: %s\n", why.c_str());
    return 1;
  }
  for (size_t k = 0; k < all.size(); ++k) {
    if (static_cast<int>(k % static_cast<size_t>(o.shards)) == o.shard) mine.push_back(all[k]);
  }
  if (!MakeDir(o.out, &why)) {
    std::fprintf(stderr, "sharp_eval: %s\n", why.c_str());
    return 1;
  }
  const int ma_last = o.last_time_given ? o.last_time : kMaDefaultLastTime;
  Progress progress(o, mine.size());
  const uint64_t t0 = sharp::platform::MonotonicNanos();
  int errors = 0;
  std::vector<std::string> ids;
  for (size_t k = 0; k < mine.size(); ++k) {
    const std::string& path = mine[k];
    const uint64_t s0 = sharp::platform::MonotonicNanos();
    EvalRecord rec;
    rec.file = std::filesystem::path(path).filename().string();
    Scenario sc;
    std::string error;
    if (!ReadScenarioFile(path, &sc, &error)) {
      rec.scenario_id = std::filesystem::path(path).stem().string();
      rec.error = error;
    } else {
      rec.scenario_id = sc.scenario_id;
      ev.Evaluate(sc, o.last_time, ma_last, &rec);
    }
    if (!rec.error.empty()) {
      ++errors;
      std::fprintf(stderr, "sharp_eval: %s: %s\n", path.c_str(), rec.error.c_str());
    }
    ids.push_back(rec.scenario_id);
    rec.scenario_ms = static_cast<double>(sharp::platform::MonotonicNanos() - s0) * 1e-6;
    const std::string out = o.out + "/" + RecordFileName(rec.scenario_id);
    const std::string tmp = out + ".tmp." + std::to_string(getpid());
    if (!WriteTextFile(tmp, RecordToJson(rec), &error) || std::rename(tmp.c_str(), out.c_str()) != 0) {
      std::fprintf(stderr, "sharp_eval: %s: cannot write (%s)\n", out.c_str(), error.c_str());
      std::remove(tmp.c_str());
      return 1;
    }
    progress.Update(k + 1, k + 1 == mine.size());
  }
  std::sort(ids.begin(), ids.end());
  for (size_t i = 1; i < ids.size(); ++i) {
    if (ids[i] == ids[i - 1]) {
      std::fprintf(stderr, "sharp_eval: scenario id %s appears in two files of this shard\n", ids[i].c_str());
      return 1;
    }
  }
  const double s = static_cast<double>(sharp::platform::MonotonicNanos() - t0) * 1e-9;
  std::printf("run: shard %d/%d: %zu of %zu scenarios in %.1f s (%.2f/s), %d errors -> %s\n", o.shard, o.shards,
              mine.size(), all.size(), s, s > 0 ? static_cast<double>(mine.size()) / s : 0.0, errors, o.out.c_str());
  return errors ? 1 : 0;
}

int Merge(int argc, char** argv) {
  std::string out;
  std::vector<std::string> dirs;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out") {
      if (i + 1 >= argc) return Usage("missing value after --out");
      out = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      return Usage(("unknown option " + a).c_str());
    } else {
      dirs.push_back(a);
    }
  }
  if (out.empty() || dirs.empty()) return Usage("merge needs --out DIR and at least one RECORD_DIR");
  std::vector<EvalRecord> recs;
  std::string error;
  if (!LoadRecords(dirs, &recs, &error)) {
    std::fprintf(stderr, "sharp_eval merge: %s\n", error.c_str());
    return 1;
  }
  return MergeRecords(recs, out);
}

int Check(int argc, char** argv) {
  if (argc < 4) return Usage("check needs MANIFEST and at least one RECORD_DIR");
  std::vector<std::string> dirs(argv + 3, argv + argc);
  for (const auto& d : dirs) {
    if (!d.empty() && d[0] == '-') return Usage(("unknown option " + d).c_str());
  }
  std::vector<EvalRecord> recs;
  std::string error;
  if (!LoadRecords(dirs, &recs, &error)) {
    std::fprintf(stderr, "sharp_eval check: %s\n", error.c_str());
    return 2;
  }
  return CheckRecords(argv[2], recs);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return Usage("missing command (run, merge or check)");
  const std::string cmd = argv[1];
  if (cmd == "--help" || cmd == "-h") {
    Usage(nullptr);
    return 0;
  }
  if (cmd == "run") return Run(argc, argv);
  if (cmd == "merge") return Merge(argc, argv);
  if (cmd == "check") return Check(argc, argv);
  return Usage(("unknown command " + cmd).c_str());
}
