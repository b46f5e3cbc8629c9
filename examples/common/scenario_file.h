// Reading sharp-scenario files (docs/scenario_format.md, version 1) and
// building the world-frame scene windows the replay feeds to the engine.
//
// Host tool code: it allocates (std::vector, std::string) and reports every
// defect as an error string naming the file and line; nothing throws. The
// reader is as strict as the reference reader tests/python/scenario_file.py:
// magic and version, field syntax (numbers read with std::from_chars, so the
// float64 values are exactly the ones written), counts, increasing
// timesteps, unique track and lane ids, the trailing `end`, and that the
// focal, AV and scored tracks exist.
//
// Window builder: the window ending at frame `end_step - 1` covers frames
// end_step - 10 .. end_step - 1 (the official split point `cur_step` =
// end_step; prediction time end_step * timestep_s, e.g. 1 s for end_step 10).
// Tracks with a state in the window become SceneInput tracks in file order
// (the parquet's order of first appearance, as the official extractor sees
// them); every lane becomes a SceneInput lane in file order; time_s =
// end_step * timestep_s in double (the official `step * 0.1`).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "sharp/scene/quirk_mode.h"
#include "sharp/scene/scene_input.h"
#include "sharp/scene/scene_input_av1.h"
#include "sharp/scene/scene_input_nuscenes.h"

namespace sharp::tools {

struct ScenarioState {
  int timestep = 0;
  double x = 0.0, y = 0.0, heading = 0.0, vx = 0.0, vy = 0.0;
};

// The dataset of a file (version 2's `dataset` line; version 1 is AV2).
enum class ScenarioDataset { kAv2, kAv1, kNuscenes };

struct ScenarioTrack {
  std::string track_id;  // as in the file ("AV" or decimal)
  int64_t int_id = 0;    // the model's id: int(track_id), 0 for "AV"
  // AV2: index of scene::ObjectType; AV1: 0 AGENT, 1 AV, 2 OTHERS; nuScenes:
  // scene::nuscenes::CategoryId of the category name (DatasetObjectType).
  int object_type = 0;
  std::string object_type_name;  // as in the file
  int category = 0;      // AV2 TrackCategory 0..3
  std::vector<ScenarioState> states;  // increasing timesteps

  // The state at `timestep`, or null.
  const ScenarioState* At(int timestep) const;
};

struct ScenarioLane {
  int64_t lane_id = 0;
  std::string lane_type;  // VEHICLE, BIKE or BUS
  bool is_intersection = false;
  std::vector<std::array<double, 3>> centerline;  // x, y, z
};

struct Scenario {
  int version = 1;
  ScenarioDataset dataset = ScenarioDataset::kAv2;
  std::string scenario_id;
  std::string city;
  int64_t map_id = 0;
  int num_timesteps = 0;
  int num_history = 0;
  double timestep_s = 0.0;
  double start_timestamp_ns = 0.0;
  double end_timestamp_ns = 0.0;
  std::string focal_track_id;
  std::string av_track_id;  // empty if none
  std::vector<std::string> scored_track_ids;
  std::vector<ScenarioTrack> tracks;
  std::vector<ScenarioLane> lanes;

  // Index into tracks of the track with that file id (or int id), or -1.
  int FindTrack(const std::string& track_id) const;
  int FindTrackByIntId(int64_t int_id) const;
};

// Parses a whole file image; `name` prefixes the error messages.
bool ParseScenario(const std::string& text, const std::string& name, Scenario* out, std::string* error);

// Reads and parses `path`.
bool ReadScenarioFile(const std::string& path, Scenario* out, std::string* error);

// AV2 object type name -> scene::ObjectType index, or -1.
int ObjectTypeIndex(const std::string& name);
// A dataset's object type token -> ScenarioTrack::object_type, or -1.
int DatasetObjectType(ScenarioDataset dataset, const std::string& name);
const char* ObjectTypeName(int index);

// Fills `out` with the window ending at frame end_step - 1 (see the top of
// this file) and no targets. Fails when end_step is outside
// [kHistoryFrames, num_timesteps], when more tracks have a state in the
// window than SceneInput holds, when there are more lanes than it holds, or
// when a lane does not have exactly 20 centerline points.
bool BuildWindow(const Scenario& sc, int end_step, scene::SceneInput* out, std::string* error);

// The AV1 / nuScenes windows (dataset av1 / nuscenes; docs/presets_data.md):
// every track of the file in file order (the official extractor's row order;
// id = int(track_id), the official agent id when the file numbers tracks by
// row), every lane (exactly 10 / 20 points), time_s = end_step * timestep_s
// (AV1) or (end_step - 1) * timestep_s (nuScenes), no targets. The official
// look-ahead values are filled from the file in every mode (AV1: frame 0 and
// frames 2k-7, 2k-6; nuScenes: sample min(k + 12, num_timesteps) - 1); the
// preprocessing reads them only with QuirkMode::kOfficialReplay.
bool BuildWindowAv1(const Scenario& sc, int end_step, scene::QuirkMode quirks, scene::av1::SceneInput* out,
                    std::string* error);
bool BuildWindowNuscenes(const Scenario& sc, int end_step, scene::QuirkMode quirks,
                         scene::nuscenes::SceneInput* out, std::string* error);

}  // namespace sharp::tools
