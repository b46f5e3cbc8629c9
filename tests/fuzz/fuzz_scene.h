// Fuzzed world-frame scenes (scene::SceneInput) for the engine fuzz targets.
//
// An input is a short stream: 1-4 steps, 1 s apart by default. Each step
// starts from a plausible synthetic scene (a straight road in AV2-like city
// coordinates, 1-12 tracks driving on 0-24 lane segments) and the bytes then
// apply up to 8 edits: a value of one frame field of one track (x, y,
// heading, vx, vy, or the valid flag), a whole track shifted, a track's type
// or id, a lane point, time_s, or a raw count. Values come from a palette of
// magnitudes (0, subnormal, 1 ... 1e18, 1e30, FLT_MAX, beyond float32, 1e300,
// Inf, NaN, both signs), absolute or added to the current value, or are raw
// float/double bits (up to 8 edits per step). Then 1-5 target ids (or none), mostly ids of the scene's tracks.
// So mutations stay near valid scenes (the model runs) while every input
// field sees every magnitude, for targets and non-targets, on first and on
// streaming steps.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include "fuzz_common.h"
#include "sharp/scene/scene_input.h"

namespace sharp::fuzz {

inline double PaletteValue(uint8_t code) {
  static const double kPalette[] = {0.0,
                                    4.9e-324,
                                    1.4e-45,
                                    1e-7,
                                    0.5,
                                    3.0,
                                    150.0,
                                    1e4,
                                    1.6e6,
                                    1e9,
                                    1e15,
                                    1e18,
                                    1e30,
                                    3.4028234663852886e38,
                                    3.5e38,
                                    1e300,
                                    std::numeric_limits<double>::infinity(),
                                    std::numeric_limits<double>::quiet_NaN()};
  constexpr int kN = sizeof(kPalette) / sizeof(kPalette[0]);
  const double v = kPalette[(code >> 1) % kN];
  return (code & 1) ? -v : v;
}

// A new value for a field that holds `current`.
inline double FuzzValue(ByteReader& in, double current) {
  const uint8_t mode = in.U8();
  switch (mode % 8) {
    case 0:
    case 1:
      return PaletteValue(in.U8());
    case 2:
    case 3:
      return current + PaletteValue(in.U8());
    case 4:
      return static_cast<double>(in.F32Bits());
    case 5:
      return in.F64Bits();
    default:  // a small jitter: keeps scenes plausible
      return current + static_cast<int8_t>(in.U8()) * 0.25;
  }
}

struct FuzzSceneLimits {
  int max_tracks = 12;
  int max_lanes = 24;
  int max_targets = 5;
};

namespace scene_detail {
constexpr double kOx = 4821.37, kOy = -1936.52, kHeading = 0.35;
inline void RoadPoint(double s, double lat, double* x, double* y) {
  const double c = std::cos(kHeading), sn = std::sin(kHeading);
  *x = kOx + s * c - lat * sn;
  *y = kOy + s * sn + lat * c;
}
}  // namespace scene_detail

// Extra coverage features for libFuzzer (its __libfuzzer_extra_counters
// section): the model blocks are outside the coverage instrumentation
// (coverage_ignore.txt), so without these an input whose steps are accepted
// and run the model looks no different from one refused at the first check.
// The targets count accepted steps, kOk and refused rows by status, and the
// magnitude of the largest value the accepted steps fed, so the corpus keeps
// inputs that reach the model with extreme values.
inline uint8_t* ExtraCounters() {
  __attribute__((used, section("__libfuzzer_extra_counters"))) static uint8_t counters[512];
  return counters;
}
inline void Feature(int index) {
  uint8_t& c = ExtraCounters()[index & 511];
  if (c < 255) ++c;
}

// Feature buckets 0..63 for the binary exponent of max |value| over the valid
// frames and the lanes of an accepted scene.
inline int MagnitudeBucket(const scene::SceneInput& sc) {
  double m = std::fabs(sc.time_s);
  for (int t = 0; t < sc.num_tracks; ++t) {
    for (const scene::TrackFrame& f : sc.tracks[t].frames) {
      if (!f.valid) continue;
      for (double v : {f.x, f.y, f.heading, f.vx, f.vy}) m = std::fmax(m, std::fabs(v));
    }
  }
  for (int l = 0; l < sc.num_lanes; ++l) {
    for (const auto& p : sc.lanes[l].centerline) m = std::fmax(m, std::fmax(std::fabs(p[0]), std::fabs(p[1])));
  }
  int e = 0;
  std::frexp(m, &e);
  return e <= 0 ? 0 : (e >= 128 ? 63 : e / 2);
}

// Step `step` (0-based) of a stream: fills *sc from the bytes.
inline void DecodeScene(ByteReader& in, int step, const FuzzSceneLimits& lim, scene::SceneInput* sc) {
  using scene_detail::RoadPoint;
  const int end_step = 10 + 10 * step;  // frames end_step-10 .. end_step-1
  sc->time_s = end_step * 0.1;
  sc->num_targets = 0;  // a raw count edit of the previous step must not stay

  // Zero bytes (an input cut short) give the full scene: max tracks and lanes.
  const int n_tracks = lim.max_tracks - in.U8() % lim.max_tracks;
  const int n_lanes = lim.max_lanes - in.U8() % (lim.max_lanes + 1);
  sc->num_tracks = n_tracks;
  for (int t = 0; t < n_tracks; ++t) {
    scene::Track& tr = sc->tracks[t];
    tr.id = 100 + t;
    tr.type = (t % 5 == 4) ? scene::ObjectType::kPedestrian : scene::ObjectType::kVehicle;
    const double s0 = -30.0 + 9.0 * t, lat = -3.5 + 3.5 * (t % 3), speed = 2.0 + t;
    for (int k = 0; k < scene::kHistoryFrames; ++k) {
      const int f = end_step - scene::kHistoryFrames + k;
      scene::TrackFrame& fr = tr.frames[k];
      RoadPoint(s0 + speed * 0.1 * f, lat, &fr.x, &fr.y);
      fr.heading = scene_detail::kHeading;
      fr.vx = speed * std::cos(scene_detail::kHeading);
      fr.vy = speed * std::sin(scene_detail::kHeading);
      fr.valid = true;
    }
  }
  sc->num_lanes = n_lanes;
  for (int l = 0; l < n_lanes; ++l) {
    scene::LaneSegment& lane = sc->lanes[l];
    lane.id = 1000 + l;
    const int line = l % 3, seg = l / 3;
    for (int p = 0; p < scene::kLanePoints; ++p) {
      RoadPoint(-80.0 + 30.0 * seg + 30.0 * p / (scene::kLanePoints - 1), -3.5 + 3.5 * line, &lane.centerline[p][0],
                &lane.centerline[p][1]);
    }
  }

  const int n_edits = in.U8() % 9;
  for (int e = 0; e < n_edits; ++e) {
    const uint8_t kind = in.U8() % 20;  // 9..19: the raw count only for 19
    if (kind <= 3) {  // one frame field
      scene::TrackFrame& fr = sc->tracks[in.U8() % n_tracks].frames[in.U8() % scene::kHistoryFrames];
      switch (in.U8() % 6) {
        case 0: fr.x = FuzzValue(in, fr.x); break;
        case 1: fr.y = FuzzValue(in, fr.y); break;
        case 2: fr.heading = FuzzValue(in, fr.heading); break;
        case 3: fr.vx = FuzzValue(in, fr.vx); break;
        case 4: fr.vy = FuzzValue(in, fr.vy); break;
        default: fr.valid = !fr.valid; break;
      }
    } else if (kind == 4) {  // a whole track shifted (a jump of the track)
      scene::Track& tr = sc->tracks[in.U8() % n_tracks];
      const double dx = FuzzValue(in, 0.0), dy = FuzzValue(in, 0.0);
      for (scene::TrackFrame& fr : tr.frames) {
        fr.x += dx;
        fr.y += dy;
      }
    } else if (kind == 5) {  // type (may be outside the enum) or id (may collide)
      scene::Track& tr = sc->tracks[in.U8() % n_tracks];
      const uint8_t v = in.U8();
      if (v & 1) {
        tr.type = static_cast<scene::ObjectType>(in.U8());
      } else {
        tr.id = static_cast<int64_t>(in.U64());
      }
    } else if (kind == 6) {  // one lane point
      if (n_lanes == 0) continue;
      scene::LaneSegment& lane = sc->lanes[in.U8() % n_lanes];
      double& v = lane.centerline[in.U8() % scene::kLanePoints][in.U8() & 1];
      v = FuzzValue(in, v);
    } else if (kind == 7) {  // the clock
      sc->time_s = FuzzValue(in, sc->time_s);
    } else if (kind == 8) {  // a valid frame mask for one track
      scene::Track& tr = sc->tracks[in.U8() % n_tracks];
      const uint16_t mask = in.U16();
      for (int k = 0; k < scene::kHistoryFrames; ++k) tr.frames[k].valid = ((mask >> k) & 1) == 0;
    } else if (kind < 19) {  // more frame values: most edits stay on tracks
      scene::TrackFrame& fr = sc->tracks[in.U8() % n_tracks].frames[in.U8() % scene::kHistoryFrames];
      double* fields[] = {&fr.x, &fr.y, &fr.heading, &fr.vx, &fr.vy};
      double& v = *fields[in.U8() % 5];
      v = FuzzValue(in, v);
    } else {  // a raw count outside the capacity (negative or capacity + 1): refused before any read
      const int v = static_cast<int8_t>(in.U8());
      switch (in.U8() % 3) {
        case 0: sc->num_tracks = v < 0 ? v : scene::kMaxTracks + 1; break;
        case 1: sc->num_lanes = v < 0 ? v : scene::kMaxLanes + 1; break;
        default: sc->num_targets = v < 0 ? v : scene::kMaxTargets + 1; break;
      }
    }
  }

  // 1..max_targets targets (0 for the byte 0xff): an input cut short still runs the model on track 0.
  const uint8_t tb = in.U8();
  const int n_targets = tb == 0xff ? 0 : 1 + tb % lim.max_targets;
  const bool raw_count = sc->num_targets < 0 || sc->num_targets > scene::kMaxTargets;
  if (!raw_count) sc->num_targets = n_targets;
  for (int i = 0; i < n_targets; ++i) {
    const uint8_t v = in.U8();
    sc->target_ids[i] = v < 224 ? sc->tracks[v % n_tracks].id : static_cast<int64_t>(v) - 200;
  }
}

}  // namespace sharp::fuzz
