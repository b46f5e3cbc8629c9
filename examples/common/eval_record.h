// sharp_eval's per-scenario record (docs/fleet_replay.md): what one scenario's
// replay produced, as `DIR/<scenario id>.json`.
//
// Identity and timing are kept apart: everything outside `timing` is a
// function of the scenario file and the weights only (same bits whatever the
// shard, the order or the machine load); `timing` holds wall-clock step times
// and is never compared or merged into the manifest or the metric tables.
//
// Hashes are FNV-1a 64 over the bytes sharp_replay hashes (replay_common.h):
//   engine hash: sharp_replay's (or sharp_replay --multi-agent's) `hash:`
//     line for the same scenario and weights;
//   step hash:   the step part alone (time, status, counts);
//   target/row hash: that target's (row's) part alone, a fresh hash per step;
//   worlds hash (multi-agent): the K worlds' part of the step.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/replay_common.h"

namespace sharp::tools {

inline constexpr const char* kEvalRecordFormat = "sharp-eval-record 1";

struct EvalTarget {
  int64_t id = 0;
  std::string role;    // focal / scored
  std::string status;  // StatusName of the target (SA) or row (MA)
  uint64_t hash = 0;
  TargetMetrics metrics;  // SA, when metrics.horizon > 0
};

struct EvalMaMetrics {
  bool valid = false;
  int horizon = 0, agents = 0, missed = 0, best_world = 0;
  double avg_min_ade = 0, avg_min_fde = 0, actor_mr = 0, avg_brier_min_fde = 0;
};

struct EvalStep {
  int t = 0;  // prediction time, s (window frames 10t-10 .. 10t-1)
  std::string status;
  uint64_t hash = 0;         // step part
  uint64_t worlds_hash = 0;  // MA only
  std::vector<EvalTarget> targets;  // SA targets / MA rows, in row order
  EvalMaMetrics ma;                 // MA only
  double ms = 0.0;                  // timing, not identity
};

struct EvalEngine {
  bool present = false;
  std::string weights;  // FNV-1a 64 of the blob file, 16 hex digits
  uint64_t hash = 0;    // sharp_replay's hash
  std::vector<EvalStep> steps;
};

struct EvalRecord {
  std::string scenario_id;
  std::string file;   // the scenario file's name (no directory)
  std::string error;  // non-empty: the scenario could not be replayed
  EvalEngine sa, ma;
  double scenario_ms = 0.0;  // timing: read + replay of the scenario
};

std::string Hex16(uint64_t v);
bool ParseHex16(const std::string& s, uint64_t* v);

std::string RecordToJson(const EvalRecord& r);
bool RecordFromJson(const std::string& text, EvalRecord* r, std::string* error);

// Step-time statistics (ms) of one engine's steps: n, total, mean, min, p50, max.
struct StepTimes {
  int n = 0;
  double total = 0, mean = 0, min = 0, p50 = 0, max = 0;
};
StepTimes StepTimeStats(const EvalEngine& e);

}  // namespace sharp::tools
