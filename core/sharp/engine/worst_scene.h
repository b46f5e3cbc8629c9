// The worst scene of an AV2 world-frame engine configuration: the input that
// makes the most work a step of WorldEngine<Cfg> or MultiAgentWorldEngine<Cfg>
// can be asked for, for instruction counts, timing bounds and their tests.
//
//   static scene::SceneInput scene;
//   MakeWorstScene(WorstWorldTargets<Cfg>(), /*seed=*/1, /*time_s=*/1.0, &scene);
//   engine.SetProfileFullTargetSets(true);   // profiling only (engine_core.h)
//   engine.Step(scene, &result);             // then again at time_s + 1 s: streaming
//
// What makes it the worst: every input capacity is used (scene::kMaxTracks
// tracks valid in every frame, scene::kMaxLanes lanes valid at every point),
// and every track and lane is within reach of every target: token centres
// within `radius_m` of one point, so each target keeps Cfg::kMaxAgents agents
// and Cfg::kMaxLanes lanes (more pass the 150 m rules than the model holds:
// the nearest are kept, preprocess.h), every agent lies 1 m beside a lane
// point (the 5 m outlier rule keeps it), and there are as many targets as the
// engine steps models for (WorstWorldTargets, WorstMultiAgentRows). With
// radius_m <= 15 every token is within 30 m of every other, so target sets
// are full wherever an endpoint falls near the scene; the profiling call
// makes them full whatever the endpoints. radius_m <= 50 keeps every token
// of every target (two points at most 100 m apart), other values do not.
//
// `seed` changes every value (positions, headings, speeds, types, lane
// geometry), never a count, a mask or an id: track i has id i + 1 and the
// targets are tracks 0 .. num_targets - 1, so the scenes of two steps with
// different seeds continue the same streams. Pure code: no heap, no OS, no
// libm (ops::SinCosD); the same scene on every platform.
#pragma once

#include <cstdint>

#include "sharp/ops/float_math.h"
#include "sharp/scene/scene_input.h"

namespace sharp::engine {

// Token centres of the worst scene lie within this radius (metres) of one point.
inline constexpr double kWorstSceneRadiusM = 10.0;

// Targets of the worst WorldEngine<Cfg> step: one per stream slot (a target
// beyond the slots gets kEngineSlotsFull after its preprocessing, never a
// model step).
template <class Cfg>
constexpr int WorstWorldTargets() {
  return Cfg::kMaxStreams < scene::kMaxTargets ? Cfg::kMaxStreams : scene::kMaxTargets;
}

// Rows of the worst MultiAgentWorldEngine<Cfg> step.
template <class Cfg>
constexpr int WorstMultiAgentRows() {
  return Cfg::kMaxRows;
}

namespace detail {

// Deterministic pseudo-random numbers (no <random>: identical on every library).
struct WorstSceneLcg {
  uint64_t s;
  double Uniform(double lo, double hi) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * static_cast<double>((s >> 40) & 0xFFFFFF) / 16777216.0;
  }
};

// A unit direction of angle a (radians).
inline void Direction(double a, double* dx, double* dy) {
  ops::SinCosD(static_cast<float>(a), dy, dx);
}

// Lane m: 20 points 0.5 m apart along a random direction, its centre
// (points 9 and 10) within radius_m * 0.8 of (cx, cy).
inline void FillWorstLane(int m, double cx, double cy, double radius_m, WorstSceneLcg& rng,
                          scene::LaneSegment* lane) {
  double ux, uy, dx, dy;
  Direction(rng.Uniform(-3.1, 3.1), &ux, &uy);
  const double r = 0.8 * radius_m * rng.Uniform(0.0, 1.0);
  Direction(rng.Uniform(-3.1, 3.1), &dx, &dy);
  const double lx = cx + r * ux, ly = cy + r * uy;
  lane->id = 1000 + m;
  for (int p = 0; p < scene::kLanePoints; ++p) {
    const double s = (static_cast<double>(p) - 9.5) * 0.5;
    lane->centerline[p][0] = lx + s * dx;
    lane->centerline[p][1] = ly + s * dy;
  }
}

// Track n: valid in every frame, moving along lane `lane` at 0.5..5 m/s, its
// current position 1 m beside the lane's point 10 (within 5 m of the lane).
inline void FillWorstTrack(int n, const scene::LaneSegment& lane, WorstSceneLcg& rng, scene::Track* track) {
  const double* p9 = lane.centerline[9];
  const double* p10 = lane.centerline[10];
  const double dx = (p10[0] - p9[0]) * 2.0, dy = (p10[1] - p9[1]) * 2.0;  // unit: points are 0.5 m apart
  const double speed = rng.Uniform(0.5, 5.0);
  const double heading_noise = rng.Uniform(-0.1, 0.1);
  const double side = n % 2 == 0 ? 1.0 : -1.0;
  const double x9 = p10[0] - side * dy, y9 = p10[1] + side * dx;
  double hx, hy;
  const double heading = static_cast<double>(ops::Atan2F(static_cast<float>(dy), static_cast<float>(dx))) + heading_noise;
  Direction(heading, &hx, &hy);
  track->id = n + 1;
  track->type = static_cast<scene::ObjectType>(static_cast<int>(rng.Uniform(0.0, 5.0)) % scene::kNumObjectTypes);
  for (int t = 0; t < scene::kHistoryFrames; ++t) {
    const double back = static_cast<double>(scene::kHistoryFrames - 1 - t) * scene::kFrameS * speed;
    scene::TrackFrame& f = track->frames[t];
    f.x = x9 - back * hx;
    f.y = y9 - back * hy;
    f.heading = heading;
    f.vx = speed * hx;
    f.vy = speed * hy;
    f.valid = true;
  }
}

}  // namespace detail

// Fills *out (every field) with the worst scene of num_targets targets
// (1 .. scene::kMaxTargets) at time_s; radius_m: see the top of this file.
inline void MakeWorstScene(int num_targets, uint64_t seed, double time_s, scene::SceneInput* out,
                           double radius_m = kWorstSceneRadiusM) {
  out->Clear();
  detail::WorstSceneLcg rng{0x5eed0000ull + 7919ull * seed};
  const double cx = 4821.4 + rng.Uniform(-500.0, 500.0), cy = -1936.5 + rng.Uniform(-500.0, 500.0);
  out->time_s = time_s;
  out->num_lanes = scene::kMaxLanes;
  for (int m = 0; m < scene::kMaxLanes; ++m) detail::FillWorstLane(m, cx, cy, radius_m, rng, &out->lanes[m]);
  out->num_tracks = scene::kMaxTracks;
  for (int n = 0; n < scene::kMaxTracks; ++n) {
    const int lane = (n * 4 + static_cast<int>(seed % 4)) % scene::kMaxLanes;
    detail::FillWorstTrack(n, out->lanes[lane], rng, &out->tracks[n]);
  }
  out->num_targets = num_targets < 1 ? 1 : num_targets > scene::kMaxTargets ? scene::kMaxTargets : num_targets;
  for (int t = 0; t < out->num_targets; ++t) out->target_ids[t] = out->tracks[t].id;
}

}  // namespace sharp::engine
