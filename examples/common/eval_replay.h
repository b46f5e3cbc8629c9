// sharp_eval's replay of one scenario into an EvalRecord (eval_record.h).
//
// The same replay as sharp_replay (and sharp_replay --multi-agent): the same
// engine configurations, targets/rows, windows, metrics and hash bytes
// (replay_common.h), so a record's engine hash equals sharp_replay's `hash:`
// line. One engine per kind lives for the whole process; Reset() before every
// scenario makes each scenario's bits independent of what ran before it (so of
// the shard it lands in).
#pragma once

#include <string>

#include "common/eval_record.h"
#include "common/scenario_file.h"
#include "sharp_platform/file.h"

namespace sharp::tools {

struct EvalBlob {
  std::string path;
  platform::AlignedFile file;
  bool biased = true;
  bool multi_agent = false;
  std::string fnv;  // FNV-1a 64 of the file bytes, 16 hex digits
};

// Reads the blob and its flags; false with *error set.
bool LoadEvalBlob(const std::string& path, EvalBlob* blob, std::string* error);

class ScenarioEvaluator {
 public:
  // sa / ma: the blobs (either may be null, not both); they must outlive the evaluator.
  bool Init(const EvalBlob* sa, const EvalBlob* ma, std::string* error);
  // Replays prediction times 1 .. last_time (SA) / ma_last_time (MA), while a frame after the window exists.
  void Evaluate(const Scenario& sc, int last_time, int ma_last_time, EvalRecord* out);

 private:
  const EvalBlob* sa_ = nullptr;
  const EvalBlob* ma_ = nullptr;
};

}  // namespace sharp::tools
