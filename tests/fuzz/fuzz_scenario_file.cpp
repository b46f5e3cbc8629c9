// libFuzzer target: the sharp-scenario reader (examples/common/scenario_file.h)
// on arbitrary text, then the window builder on every window the parsed
// scenario allows plus the out-of-range ones. Checks: no sanitizer report;
// an accepted file satisfies what the reader promises (counts, increasing
// timesteps, ids found, focal/AV/scored tracks present); a refusal has an
// error message naming the file; an accepted window fits SceneInput and
// holds only finite values in its valid frames and lanes, no targets.
// Seeds: tests/data/fuzz_corpus/scenario_file/ (small hand-made files and a
// cut of the AV2 test scenario); .ci/fuzz.sh adds the whole AV2 scenario
// made by codegen/av2-import when Node.js is there.
#include <cmath>
#include <cstdint>
#include <string>

#include "common/scenario_file.h"
#include "fuzz_common.h"
#include "sharp/scene/scene_input.h"

namespace {

sharp::scene::SceneInput g_scene;

using sharp::fuzz::Violation;

void CheckScenario(const sharp::tools::Scenario& sc) {
  if (sc.FindTrack(sc.focal_track_id) < 0) Violation("scenario: focal track not found");
  if (!sc.av_track_id.empty() && sc.FindTrack(sc.av_track_id) < 0) Violation("scenario: AV track not found");
  for (const std::string& id : sc.scored_track_ids) {
    if (sc.FindTrack(id) < 0) Violation("scenario: scored track not found");
  }
  for (const sharp::tools::ScenarioTrack& t : sc.tracks) {
    if (t.states.empty()) Violation("scenario: a track without states");
    for (size_t i = 0; i < t.states.size(); ++i) {
      const int ts = t.states[i].timestep;
      if (ts < 0 || ts >= sc.num_timesteps) Violation("scenario: timestep outside the clock");
      if (i > 0 && ts <= t.states[i - 1].timestep) Violation("scenario: timesteps not increasing");
      if (t.At(ts) != &t.states[i]) Violation("scenario: At() does not find a state");
    }
    if (sc.FindTrackByIntId(t.int_id) < 0) Violation("scenario: int id not found");
    if (sharp::tools::ObjectTypeName(t.object_type) == nullptr) Violation("scenario: object type");
  }
}

void CheckWindow(const sharp::scene::SceneInput& s) {
  if (s.num_tracks < 0 || s.num_tracks > sharp::scene::kMaxTracks) Violation("window: track count");
  if (s.num_lanes < 0 || s.num_lanes > sharp::scene::kMaxLanes) Violation("window: lane count");
  if (s.num_targets != 0) Violation("window: targets set");
  if (!std::isfinite(s.time_s)) Violation("window: time_s not finite");
  for (int t = 0; t < s.num_tracks; ++t) {
    for (const sharp::scene::TrackFrame& f : s.tracks[t].frames) {
      if (f.valid && !(std::isfinite(f.x) && std::isfinite(f.y) && std::isfinite(f.heading) && std::isfinite(f.vx) &&
                       std::isfinite(f.vy))) {
        Violation("window: a valid frame holds a non-finite value");
      }
    }
  }
  for (int l = 0; l < s.num_lanes; ++l) {
    for (const auto& p : s.lanes[l].centerline) {
      if (!std::isfinite(p[0]) || !std::isfinite(p[1])) Violation("window: a lane point is not finite");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  sharp::tools::Scenario sc;
  std::string error;
  if (!sharp::tools::ParseScenario(text, "fuzz.scenario", &sc, &error)) {
    if (error.empty()) Violation("ParseScenario: refused without a message");
    return 0;
  }
  CheckScenario(sc);
  const int last = sc.num_timesteps;
  for (int end : {-1, 0, sharp::scene::kHistoryFrames - 1, sharp::scene::kHistoryFrames, sc.num_history,
                  (sharp::scene::kHistoryFrames + last) / 2, last, last + 1}) {
    std::string werr;
    if (sharp::tools::BuildWindow(sc, end, &g_scene, &werr)) {
      if (end < sharp::scene::kHistoryFrames || end > last) Violation("BuildWindow: a window outside the clock");
      CheckWindow(g_scene);
    } else if (werr.empty()) {
      Violation("BuildWindow: refused without a message");
    }
  }
  return 0;
}
