// Shared pieces of the hardening tests (tests/cpp/test_hardening_*.cpp:
// faults in the world-frame input): a small synthetic world in AV2-like
// city coordinates (the world of test_world_engine.cpp: three lanes of 30 m
// segments along a road, vehicles, a bus, a pedestrian, a cyclist, the AV),
// the multi-agent fixture blob, finiteness checks of the engines' results,
// and a step hash.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "sharp/blob/blob_loader.h"
#include "sharp/model_config.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"

namespace sharp::testing::hardening {

constexpr double kOx = 4821.37, kOy = -1936.52;  // city-frame offset, like AV2
constexpr double kRoadHeading = 0.35;

struct SynthTrack {
  int64_t id;
  scene::ObjectType type;
  double s0, lat, speed;  // along-road position at frame 0, lateral offset, m/s
};

inline const std::vector<SynthTrack>& Tracks() {
  using scene::ObjectType;
  static const std::vector<SynthTrack> t = {
      {101, ObjectType::kVehicle, 0.0, 0.0, 8.0},     {102, ObjectType::kVehicle, 25.0, 3.5, 10.0},
      {103, ObjectType::kVehicle, -20.0, -3.5, 6.0},  {104, ObjectType::kBus, 45.0, 0.0, 7.0},
      {105, ObjectType::kPedestrian, 15.0, 7.0, 1.2}, {0, ObjectType::kVehicle, -35.0, 0.0, 9.0},
      {107, ObjectType::kCyclist, 5.0, 5.5, 4.0},
  };
  return t;
}

inline void RoadPoint(double s, double lat, double* x, double* y) {
  const double c = std::cos(kRoadHeading), sn = std::sin(kRoadHeading);
  *x = kOx + s * c - lat * sn;
  *y = kOy + s * sn + lat * c;
}

// One track of the world, its window ending at frame end_step - 1 (positions
// wrap every 20 s so that a long stream stays on the 360 m of road).
inline void FillTrack(const SynthTrack& t, int end_step, scene::Track* tr) {
  tr->id = t.id;
  tr->type = t.type;
  for (int k = 0; k < scene::kHistoryFrames; ++k) {
    const int f = (end_step % 200) - scene::kHistoryFrames + k;
    scene::TrackFrame& fr = tr->frames[k];
    RoadPoint(t.s0 + t.speed * 0.1 * f, t.lat, &fr.x, &fr.y);
    fr.heading = kRoadHeading;
    fr.vx = t.speed * std::cos(kRoadHeading);
    fr.vy = t.speed * std::sin(kRoadHeading);
    fr.valid = true;
  }
}

// The window ending at frame end_step - 1 (time_s = end_step * 0.1), every
// track but those in `omit`, 3 x 12 lane segments, the given targets.
inline void MakeWorld(scene::SceneInput* sc, int end_step, const std::vector<int64_t>& targets,
                      const std::set<int64_t>& omit = {}) {
  sc->time_s = end_step * 0.1;
  sc->num_tracks = 0;
  for (const SynthTrack& t : Tracks()) {
    if (omit.count(t.id)) continue;
    FillTrack(t, end_step, &sc->tracks[sc->num_tracks++]);
  }
  sc->num_lanes = 0;
  for (int line = 0; line < 3; ++line) {
    for (int seg = 0; seg < 12; ++seg) {
      scene::LaneSegment& lane = sc->lanes[sc->num_lanes++];
      lane.id = 1000 + 100 * line + seg;
      for (int p = 0; p < scene::kLanePoints; ++p) {
        RoadPoint(-80.0 + 30.0 * seg + 30.0 * p / (scene::kLanePoints - 1), -3.5 + 3.5 * line,
                  &lane.centerline[p][0], &lane.centerline[p][1]);
      }
    }
  }
  sc->num_targets = static_cast<int>(targets.size());
  for (size_t i = 0; i < targets.size(); ++i) sc->target_ids[i] = targets[i];
}

inline scene::Track* FindTrack(scene::SceneInput* sc, int64_t id) {
  for (int i = 0; i < sc->num_tracks; ++i) {
    if (sc->tracks[i].id == id) return &sc->tracks[i];
  }
  return nullptr;
}

// rt_ma_seed4.bin loaded for `config`, or null (fixture missing).
inline const WeightBlob* MaFixtureBlob(const ModelConfig& config) {
  static platform::AlignedFile file;
  static WeightBlob blob;
  static int state = 0;  // 0 untried, 1 ok, 2 missing
  if (state == 0) {
    state = 2;
    const char* dir = std::getenv("SHARP_TESTDATA");
    if (dir != nullptr) {
      const std::string path = std::string(dir) + "/rt_ma_seed4.bin";
      if (platform::ReadFileAligned(path.c_str(), &file) &&
          LoadWeightBlob(file.data(), file.size(), config, &blob) == Status::kOk) {
        state = 1;
      }
    }
  }
  return state == 1 ? &blob : nullptr;
}

inline bool AllFinite(const double* v, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}
inline bool AllFinite(const float* v, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

// FNV-1a over bytes, chained.
inline uint64_t Fnv(uint64_t h, const void* p, size_t n) {
  const uint8_t* b = static_cast<const uint8_t*>(p);
  for (size_t i = 0; i < n; ++i) {
    h ^= b[i];
    h *= 0x100000001b3ull;
  }
  return h;
}
constexpr uint64_t kFnvSeed = 0xcbf29ce484222325ull;

// "kSceneBadTrack" -> "BadTrack": short names for the sweep tables.
inline std::string Short(Status s) {
  std::string n = StatusName(s);
  for (const char* p : {"kScene", "kStep", "kEngine", "k"}) {
    const size_t len = std::strlen(p);
    if (n.compare(0, len, p) == 0) return n.substr(len);
  }
  return n;
}

}  // namespace sharp::testing::hardening
