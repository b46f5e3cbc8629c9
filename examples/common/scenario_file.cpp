// sharp-scenario reader and window builder: see common/scenario_file.h.
#include "common/scenario_file.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <string_view>
#include <algorithm>

namespace sharp::tools {
namespace {

constexpr size_t kMaxLine = 255;
const char* const kObjectTypes[] = {"vehicle",    "pedestrian",   "motorcyclist", "cyclist",           "bus",
                                    "static",     "background",   "construction", "riderless_bicycle", "unknown"};

bool IsDigit(char c) { return c >= '0' && c <= '9'; }

// -?[0-9]+(\.[0-9]+)?([eE][-+]?[0-9]+)?
bool IsFloatSyntax(std::string_view s) {
  size_t i = 0;
  if (i < s.size() && s[i] == '-') ++i;
  const size_t int_start = i;
  while (i < s.size() && IsDigit(s[i])) ++i;
  if (i == int_start) return false;
  if (i < s.size() && s[i] == '.') {
    ++i;
    const size_t frac = i;
    while (i < s.size() && IsDigit(s[i])) ++i;
    if (i == frac) return false;
  }
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '-' || s[i] == '+')) ++i;
    const size_t exp = i;
    while (i < s.size() && IsDigit(s[i])) ++i;
    if (i == exp) return false;
  }
  return i == s.size();
}

// 0 or [1-9][0-9]*
bool IsUintSyntax(std::string_view s) {
  if (s.empty() || (s.size() > 1 && s[0] == '0')) return false;
  for (char c : s) {
    if (!IsDigit(c)) return false;
  }
  return true;
}

bool IsToken(std::string_view s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s) {
    if (c < '!' || c > '~') return false;
  }
  return true;
}

class LineReader {
 public:
  LineReader(const std::string& text, const std::string& name) : text_(text), name_(name) {}

  // Sets the error (file:line: message) and returns false.
  bool Fail(const std::string& msg) {
    if (error_.empty()) error_ = name_ + ":" + std::to_string(line_no_) + ": " + msg;
    return false;
  }
  const std::string& error() const { return error_; }
  bool at_end() const { return pos_ >= text_.size(); }

  // Next line split into fields (single spaces, no empty fields).
  bool Next(std::vector<std::string_view>* fields) {
    fields->clear();
    ++line_no_;
    if (pos_ >= text_.size()) return Fail("unexpected end of file");
    const size_t nl = text_.find('\n', pos_);
    if (nl == std::string::npos) return Fail("line without a newline (truncated file?)");
    const std::string_view line(text_.data() + pos_, nl - pos_);
    pos_ = nl + 1;
    if (line.size() > kMaxLine) return Fail("line longer than 255 characters");
    if (line.empty()) return Fail("empty line");
    size_t start = 0;
    for (size_t i = 0; i <= line.size(); ++i) {
      if (i == line.size() || line[i] == ' ') {
        if (i == start) return Fail("stray whitespace");
        fields->push_back(line.substr(start, i - start));
        start = i + 1;
      } else if (line[i] < '!' || line[i] > '~') {
        return Fail("character outside printable ASCII");
      }
    }
    return true;
  }

  // A line `key v1 .. vn`.
  bool Fields(const char* key, size_t n, std::vector<std::string_view>* f) {
    if (!Next(f)) return false;
    if ((*f)[0] != key || f->size() != n + 1) return Fail(std::string("expected '") + key + "' with " +
                                                          std::to_string(n) + " value(s)");
    f->erase(f->begin());
    return true;
  }

  bool Uint(std::string_view s, const char* what, int64_t* out) {
    if (!IsUintSyntax(s)) return Fail(std::string(what) + ": not an unsigned integer");
    const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return Fail(std::string(what) + ": out of range");
    return true;
  }

  bool Int(std::string_view s, const char* what, int max, int* out) {
    int64_t v = 0;
    if (!Uint(s, what, &v)) return false;
    if (v > max) return Fail(std::string(what) + ": too large");
    *out = static_cast<int>(v);
    return true;
  }

  bool Float(std::string_view s, const char* what, double* out) {
    if (!IsFloatSyntax(s)) return Fail(std::string(what) + ": not a decimal number");
    const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(*out)) {
      return Fail(std::string(what) + ": not a finite float64");
    }
    return true;
  }

  bool Token(std::string_view s, const char* what, std::string* out) {
    if (!IsToken(s)) return Fail(std::string(what) + ": not a token");
    *out = std::string(s);
    return true;
  }

  // AV or a uint below 2^63; sets the model's int id.
  bool TrackId(std::string_view s, const char* what, std::string* out, int64_t* int_id) {
    if (s == "AV") {
      *out = "AV";
      if (int_id) *int_id = 0;
      return true;
    }
    int64_t v = 0;
    if (!IsUintSyntax(s) || s.size() > 19) return Fail(std::string(what) + ": not a track id");
    if (!Uint(s, what, &v)) return false;
    *out = std::string(s);
    if (int_id) *int_id = v;
    return true;
  }

 private:
  const std::string& text_;
  const std::string& name_;
  size_t pos_ = 0;
  int line_no_ = 0;
  std::string error_;
};

}  // namespace

const ScenarioState* ScenarioTrack::At(int timestep) const {
  // states are few (<= 110) and sorted: binary search.
  size_t lo = 0, hi = states.size();
  while (lo < hi) {
    const size_t mid = (lo + hi) / 2;
    if (states[mid].timestep < timestep) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return lo < states.size() && states[lo].timestep == timestep ? &states[lo] : nullptr;
}

int Scenario::FindTrack(const std::string& track_id) const {
  for (size_t i = 0; i < tracks.size(); ++i) {
    if (tracks[i].track_id == track_id) return static_cast<int>(i);
  }
  return -1;
}

int Scenario::FindTrackByIntId(int64_t int_id) const {
  for (size_t i = 0; i < tracks.size(); ++i) {
    if (tracks[i].int_id == int_id) return static_cast<int>(i);
  }
  return -1;
}

int DatasetObjectType(ScenarioDataset dataset, const std::string& name) {
  switch (dataset) {
    case ScenarioDataset::kAv2:
      return ObjectTypeIndex(name);
    case ScenarioDataset::kAv1:  // Argoverse 1 OBJECT_TYPE
      return name == "AGENT" ? 0 : name == "AV" ? 1 : name == "OTHERS" ? 2 : -1;
    case ScenarioDataset::kNuscenes:  // any category name: getCatId
      return scene::nuscenes::CategoryId(name.c_str());
  }
  return -1;
}

int ObjectTypeIndex(const std::string& name) {
  for (int i = 0; i < scene::kNumObjectTypes; ++i) {
    if (name == kObjectTypes[i]) return i;
  }
  return -1;
}

const char* ObjectTypeName(int index) {
  return index >= 0 && index < scene::kNumObjectTypes ? kObjectTypes[index] : "?";
}

bool ParseScenario(const std::string& text, const std::string& name, Scenario* out, std::string* error) {
  *out = Scenario();
  LineReader r(text, name);
  std::vector<std::string_view> f;
  auto fail = [&]() {
    *error = r.error();
    return false;
  };
  if (!r.Next(&f)) return fail();
  if (f.size() != 2 || f[0] != "sharp-scenario" || (f[1] != "1" && f[1] != "2")) {
    r.Fail("expected first line 'sharp-scenario 1' or 'sharp-scenario 2'");
    return fail();
  }
  out->version = f[1] == "2" ? 2 : 1;
  if (out->version == 2) {  // version 2: the dataset line (docs/scenario_format.md)
    if (!r.Fields("dataset", 1, &f)) return fail();
    if (f[0] == "av2") {
      out->dataset = ScenarioDataset::kAv2;
    } else if (f[0] == "av1") {
      out->dataset = ScenarioDataset::kAv1;
    } else if (f[0] == "nuscenes") {
      out->dataset = ScenarioDataset::kNuscenes;
    } else {
      r.Fail("unknown dataset '" + std::string(f[0]) + "' (av2, av1 or nuscenes)");
      return fail();
    }
  }
  if (!r.Fields("scenario_id", 1, &f) || !r.Token(f[0], "scenario_id", &out->scenario_id)) return fail();
  if (!r.Fields("city", 1, &f) || !r.Token(f[0], "city", &out->city)) return fail();
  if (!r.Fields("map_id", 1, &f) || !r.Uint(f[0], "map_id", &out->map_id)) return fail();
  if (!r.Fields("num_timesteps", 1, &f) || !r.Int(f[0], "num_timesteps", 1 << 20, &out->num_timesteps)) return fail();
  if (!r.Fields("num_history", 1, &f) || !r.Int(f[0], "num_history", 1 << 20, &out->num_history)) return fail();
  if (!(out->num_history >= 1 && out->num_history < out->num_timesteps)) {
    r.Fail("num_history must be in 1 .. num_timesteps-1");
    return fail();
  }
  if (!r.Fields("timestep_s", 1, &f) || !r.Float(f[0], "timestep_s", &out->timestep_s)) return fail();
  if (!(out->timestep_s > 0.0)) {
    r.Fail("timestep_s must be positive");
    return fail();
  }
  if (!r.Fields("start_timestamp_ns", 1, &f) || !r.Float(f[0], "start_timestamp_ns", &out->start_timestamp_ns)) {
    return fail();
  }
  if (!r.Fields("end_timestamp_ns", 1, &f) || !r.Float(f[0], "end_timestamp_ns", &out->end_timestamp_ns)) {
    return fail();
  }
  if (!r.Fields("focal_track", 1, &f) || !r.TrackId(f[0], "focal_track", &out->focal_track_id, nullptr)) {
    return fail();
  }
  if (!r.Fields("av_track", 1, &f)) return fail();
  if (f[0] != "-" && !r.TrackId(f[0], "av_track", &out->av_track_id, nullptr)) return fail();
  int n_scored = 0;
  if (!r.Fields("scored_tracks", 1, &f) || !r.Int(f[0], "scored_tracks", 1 << 20, &n_scored)) return fail();
  for (int i = 0; i < n_scored; ++i) {
    std::string id;
    if (!r.Next(&f)) return fail();
    if (f.size() != 1) {
      r.Fail("expected one scored track id");
      return fail();
    }
    if (!r.TrackId(f[0], "scored track", &id, nullptr)) return fail();
    out->scored_track_ids.push_back(id);
  }

  int n_tracks = 0;
  if (!r.Fields("tracks", 1, &f) || !r.Int(f[0], "tracks", 1 << 20, &n_tracks)) return fail();
  std::set<int64_t> seen;
  for (int i = 0; i < n_tracks; ++i) {
    ScenarioTrack t;
    if (!r.Fields("track", 4, &f)) return fail();
    if (!r.TrackId(f[0], "track id", &t.track_id, &t.int_id)) return fail();
    if (!seen.insert(t.int_id).second) {
      r.Fail("duplicate track id " + t.track_id);
      return fail();
    }
    t.object_type_name = std::string(f[1]);
    t.object_type = DatasetObjectType(out->dataset, t.object_type_name);
    if (t.object_type < 0) {
      r.Fail("unknown object type '" + std::string(f[1]) + "'");
      return fail();
    }
    int n = 0;
    if (!r.Int(f[2], "category", 3, &t.category) || !r.Int(f[3], "num_states", out->num_timesteps, &n)) return fail();
    if (n < 1) {
      r.Fail("num_states must be in 1 .. num_timesteps");
      return fail();
    }
    t.states.reserve(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) {
      ScenarioState s;
      if (!r.Next(&f)) return fail();
      if (f.size() != 6) {
        r.Fail("expected 'timestep x y heading vx vy'");
        return fail();
      }
      if (!r.Int(f[0], "timestep", 1 << 20, &s.timestep)) return fail();
      if (s.timestep >= out->num_timesteps || (!t.states.empty() && s.timestep <= t.states.back().timestep)) {
        r.Fail("timesteps must increase and stay below num_timesteps");
        return fail();
      }
      if (!r.Float(f[1], "x", &s.x) || !r.Float(f[2], "y", &s.y) || !r.Float(f[3], "heading", &s.heading) ||
          !r.Float(f[4], "vx", &s.vx) || !r.Float(f[5], "vy", &s.vy)) {
        return fail();
      }
      t.states.push_back(s);
    }
    out->tracks.push_back(std::move(t));
  }

  int n_lanes = 0;
  if (!r.Fields("lanes", 1, &f) || !r.Int(f[0], "lanes", 1 << 20, &n_lanes)) return fail();
  std::set<int64_t> lane_ids;
  for (int i = 0; i < n_lanes; ++i) {
    ScenarioLane lane;
    if (!r.Fields("lane", 4, &f)) return fail();
    if (!r.Uint(f[0], "lane id", &lane.lane_id)) return fail();
    if (!lane_ids.insert(lane.lane_id).second) {
      r.Fail("duplicate lane id " + std::string(f[0]));
      return fail();
    }
    lane.lane_type = std::string(f[1]);
    if (lane.lane_type != "VEHICLE" && lane.lane_type != "BIKE" && lane.lane_type != "BUS") {
      r.Fail("unknown lane type '" + lane.lane_type + "'");
      return fail();
    }
    if (f[2] != "0" && f[2] != "1") {
      r.Fail("is_intersection must be 0 or 1");
      return fail();
    }
    lane.is_intersection = f[2] == "1";
    int n = 0;
    if (!r.Int(f[3], "num_points", 1 << 20, &n)) return fail();
    if (n < 2) {
      r.Fail("a lane needs at least 2 centerline points");
      return fail();
    }
    for (int k = 0; k < n; ++k) {
      std::array<double, 3> p{};
      if (!r.Next(&f)) return fail();
      if (f.size() != 3) {
        r.Fail("expected 'x y z'");
        return fail();
      }
      if (!r.Float(f[0], "centerline x", &p[0]) || !r.Float(f[1], "centerline y", &p[1]) ||
          !r.Float(f[2], "centerline z", &p[2])) {
        return fail();
      }
      lane.centerline.push_back(p);
    }
    out->lanes.push_back(std::move(lane));
  }
  if (!r.Next(&f)) return fail();
  if (f.size() != 1 || f[0] != "end") {
    r.Fail("expected 'end'");
    return fail();
  }
  if (!r.at_end()) {
    r.Fail("data after 'end'");
    return fail();
  }
  if (out->FindTrack(out->focal_track_id) < 0) {
    *error = name + ": focal track " + out->focal_track_id + " is not among the tracks";
    return false;
  }
  if (!out->av_track_id.empty() && out->FindTrack(out->av_track_id) < 0) {
    *error = name + ": av track " + out->av_track_id + " is not among the tracks";
    return false;
  }
  for (const auto& s : out->scored_track_ids) {
    if (out->FindTrack(s) < 0) {
      *error = name + ": scored track " + s + " is not among the tracks";
      return false;
    }
  }
  return true;
}

bool ReadScenarioFile(const std::string& path, Scenario* out, std::string* error) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    *error = path + ": cannot open";
    return false;
  }
  std::ostringstream ss;
  ss << f.rdbuf();
  if (!f && !f.eof()) {
    *error = path + ": read error";
    return false;
  }
  return ParseScenario(ss.str(), path, out, error);
}

namespace {

// The window [end_step - history, end_step) lies inside the scenario.
bool CheckWindowEnd(const Scenario& sc, int history, int end_step, std::string* error) {
  if (end_step < history || end_step > sc.num_timesteps) {
    *error = "window end step " + std::to_string(end_step) + " outside [" + std::to_string(history) + ", " +
             std::to_string(sc.num_timesteps) + "]";
    return false;
  }
  return true;
}

// Every lane of the file is a lane of the window: they must fit the SceneInput.
bool CheckLaneCount(const Scenario& sc, std::string* error) {
  if (sc.lanes.size() > static_cast<size_t>(scene::kMaxLanes)) {
    *error = std::to_string(sc.lanes.size()) + " lanes, SceneInput holds " + std::to_string(scene::kMaxLanes);
    return false;
  }
  return true;
}

// The window's lanes: every lane of the file, in file order (CheckLaneCount
// passed), P centerline points each; `user` names who needs P in the error
// ("model" for AV2, "preset").
template <int P, class Lane>
bool CopyLanes(const Scenario& sc, const char* user, Lane* lanes, int* num_lanes, std::string* error) {
  *num_lanes = static_cast<int>(sc.lanes.size());
  for (size_t l = 0; l < sc.lanes.size(); ++l) {
    const ScenarioLane& lane = sc.lanes[l];
    if (lane.centerline.size() != static_cast<size_t>(P)) {
      *error = "lane " + std::to_string(lane.lane_id) + " has " + std::to_string(lane.centerline.size()) +
               " centerline points, the " + user + " uses " + std::to_string(P);
      return false;
    }
    lanes[l].id = lane.lane_id;
    for (int p = 0; p < P; ++p) {
      lanes[l].centerline[p][0] = lane.centerline[static_cast<size_t>(p)][0];
      lanes[l].centerline[p][1] = lane.centerline[static_cast<size_t>(p)][1];
    }
  }
  return true;
}

// A preset window takes every track of the file (no track can fail after
// this), so the lane count is checked with the tracks'.
bool CheckPresetWindow(const Scenario& sc, ScenarioDataset want, int history, int end_step, std::string* error) {
  if (sc.dataset != want) {
    *error = "the scenario is not of this dataset (see its 'dataset' line)";
    return false;
  }
  if (!CheckWindowEnd(sc, history, end_step, error)) return false;
  if (sc.tracks.size() > static_cast<size_t>(scene::kMaxTracks)) {
    *error = std::to_string(sc.tracks.size()) + " tracks, SceneInput holds " + std::to_string(scene::kMaxTracks);
    return false;
  }
  return CheckLaneCount(sc, error);
}

}  // namespace

bool BuildWindow(const Scenario& sc, int end_step, scene::SceneInput* out, std::string* error) {
  constexpr int kT = scene::kHistoryFrames;
  if (sc.dataset != ScenarioDataset::kAv2) {
    *error = "not an AV2 scenario (its 'dataset' line)";
    return false;
  }
  if (!CheckWindowEnd(sc, kT, end_step, error) || !CheckLaneCount(sc, error)) return false;
  out->time_s = static_cast<double>(end_step) * sc.timestep_s;  // official: step * 0.1
  out->num_tracks = 0;
  out->num_targets = 0;
  const int first = end_step - kT;
  for (const ScenarioTrack& t : sc.tracks) {
    bool any = false;
    for (int k = 0; k < kT && !any; ++k) any = t.At(first + k) != nullptr;
    if (!any) continue;
    if (out->num_tracks >= scene::kMaxTracks) {
      *error = "more than " + std::to_string(scene::kMaxTracks) + " tracks in the window ending at step " +
               std::to_string(end_step);
      return false;
    }
    scene::Track& tr = out->tracks[out->num_tracks++];
    tr.id = t.int_id;
    tr.type = static_cast<scene::ObjectType>(t.object_type);
    for (int k = 0; k < kT; ++k) {
      const ScenarioState* s = t.At(first + k);
      scene::TrackFrame& fr = tr.frames[k];
      if (s == nullptr) {
        fr = scene::TrackFrame{};
        continue;
      }
      fr.x = s->x;
      fr.y = s->y;
      fr.heading = s->heading;
      fr.vx = s->vx;
      fr.vy = s->vy;
      fr.valid = true;
    }
  }
  return CopyLanes<scene::kLanePoints>(sc, "model", out->lanes, &out->num_lanes, error);
}

bool BuildWindowAv1(const Scenario& sc, int end_step, scene::QuirkMode quirks, scene::av1::SceneInput* out,
                    std::string* error) {
  namespace av1 = scene::av1;
  if (!CheckPresetWindow(sc, ScenarioDataset::kAv1, av1::kHistoryFrames, end_step, error)) return false;
  out->time_s = static_cast<double>(end_step) * sc.timestep_s;  // official: step * 0.1
  out->quirks = quirks;
  out->num_targets = 0;
  out->num_tracks = static_cast<int>(sc.tracks.size());
  auto point = [&](const ScenarioTrack& t, int step, av1::PointFrame* p) {
    const ScenarioState* s = step >= 0 ? t.At(step) : nullptr;
    *p = av1::PointFrame{};
    if (s != nullptr) *p = av1::PointFrame{s->x, s->y, true};
  };
  for (size_t i = 0; i < sc.tracks.size(); ++i) {
    const ScenarioTrack& t = sc.tracks[i];
    av1::Track& tr = out->tracks[i];
    tr.id = t.int_id;
    for (int k = 0; k < av1::kHistoryFrames; ++k) point(t, end_step - av1::kHistoryFrames + k, &tr.frames[k]);
    // The official look-ahead values (MODEL_NOTES_PRESETS P9, P10).
    point(t, 0, &tr.theta_anchor);
    point(t, 2 * end_step - 7, &tr.heading_frames[0]);
    point(t, 2 * end_step - 6, &tr.heading_frames[1]);
  }
  return CopyLanes<av1::kLanePoints>(sc, "preset", out->lanes, &out->num_lanes, error);
}

bool BuildWindowNuscenes(const Scenario& sc, int end_step, scene::QuirkMode quirks,
                         scene::nuscenes::SceneInput* out, std::string* error) {
  namespace nus = scene::nuscenes;
  if (!CheckPresetWindow(sc, ScenarioDataset::kNuscenes, nus::kHistoryFrames, end_step, error)) return false;
  out->time_s = static_cast<double>(end_step - 1) * sc.timestep_s;  // official: (step - 1) * 0.5
  out->quirks = quirks;
  out->num_targets = 0;
  out->num_tracks = static_cast<int>(sc.tracks.size());
  for (size_t i = 0; i < sc.tracks.size(); ++i) {
    const ScenarioTrack& t = sc.tracks[i];
    nus::Track& tr = out->tracks[i];
    tr.id = t.int_id;
    tr.category = t.object_type;
    for (int k = 0; k < nus::kHistoryFrames; ++k) {
      const ScenarioState* s = t.At(end_step - nus::kHistoryFrames + k);
      tr.frames[k] = s != nullptr ? nus::TrackFrame{s->x, s->y, s->heading, true} : nus::TrackFrame{};
    }
    // The last sample of the official dataset window [k - 2, k + 12) (P6).
    const ScenarioState* e = t.At(std::min(end_step + 12, sc.num_timesteps) - 1);
    tr.window_end_heading = e != nullptr ? nus::HeadingSample{e->heading, true} : nus::HeadingSample{};
  }
  return CopyLanes<nus::kLanePoints>(sc, "preset", out->lanes, &out->num_lanes, error);
}

}  // namespace sharp::tools
