// sharp_eval merge and check (docs/fleet_replay.md).
//
// merge: records of any number of shards -> the golden manifest and the
// metric tables, in scenario-id order (byte order), so the outputs are the
// same bits whatever the shard count, the shard order or the directories:
//   manifest.txt        one line per scenario: `<id> <sa hash> <ma hash>` (the
//                       engines' sharp_replay hashes, `-` where not run);
//   manifest.steps.txt  one line per scenario, engine and step: the step's
//                       status and hash and every target's (row's) id, role,
//                       status and hash; check uses it to name the first
//                       differing step and target;
//   metrics.md/.json    SA metrics per prediction time, MA metrics per
//                       prediction time and at each scenario's last step,
//                       status counts (no times);
//   timing.md/.json     step-time statistics (not part of the identity).
// check: a run's records against a manifest; lists every scenario whose bits
// changed (with its first differing step and target), missing or new.
#pragma once

#include <string>
#include <vector>

#include "common/eval_record.h"

namespace sharp::tools {

// Reads every *.json record of the directories (not recursive), sorted by
// scenario id. A scenario in two records is an error unless both have the
// same bits. false with *error set.
bool LoadRecords(const std::vector<std::string>& dirs, std::vector<EvalRecord>* out, std::string* error);

// The manifest's and the steps file's text of sorted records.
std::string ManifestText(const std::vector<EvalRecord>& recs);
std::string StepsText(const std::vector<EvalRecord>& recs);

// Writes the merge outputs into out_dir; returns the exit status (0, or 1 with a message on stderr).
int MergeRecords(const std::vector<EvalRecord>& recs, const std::string& out_dir);

// The steps file that belongs to a manifest: manifest.txt -> manifest.steps.txt.
std::string StepsPathFor(const std::string& manifest_path);

// Prints the comparison; returns 0 (same bits), 1 (differences) or 2 (unreadable manifest).
int CheckRecords(const std::string& manifest_path, const std::vector<EvalRecord>& recs);

}  // namespace sharp::tools
