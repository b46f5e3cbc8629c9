#include "full_scene.h"

#include <cmath>
#include <cstdint>

namespace sharp::wcet {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kOriginX = 4821.4, kOriginY = -1936.5;  // an AV2-like city frame
constexpr double kLaneCentreRadius = 8.0;   // lane centres within this of the origin
constexpr double kLaneHalfLength = 4.75;    // half a centerline
constexpr double kAmplitude = 4.0;          // tracks stay on their lane's centerline

// Deterministic numbers (no <random>: the same scene on every libstdc++).
struct Lcg {
  uint64_t s;
  double Uniform(double lo, double hi) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * static_cast<double>((s >> 40) & 0xFFFFFF) / 16777216.0;
  }
};

}  // namespace

FullScene::FullScene(int lane_points)
    : spacing_(2.0 * kLaneHalfLength / static_cast<double>(lane_points - 1)) {
  Lcg rng{20240601};
  for (Lane& l : lanes_) {
    const double r = kLaneCentreRadius * std::sqrt(rng.Uniform(0.0, 1.0)), a = rng.Uniform(-kPi, kPi);
    const double dir = rng.Uniform(-kPi, kPi);
    l = Lane{kOriginX + r * std::cos(a), kOriginY + r * std::sin(a), std::cos(dir), std::sin(dir)};
  }
  for (int i = 0; i < scene::kMaxTracks; ++i) {
    const double period = rng.Uniform(6.0, 14.0);
    motion_[i] = Motion{(i * 4) % scene::kMaxLanes, kAmplitude, 2.0 * kPi / period, rng.Uniform(-kPi, kPi)};
  }
}

const char* FullScene::Description() {
  return "full capacity: 128 tracks valid in every frame, 512 lanes, all within 12.75 m of one point; "
         "tracks move along their lanes (<= 4.2 m/s); steps 1 s apart";
}

FullScene::State FullScene::At(int track, double t) const {
  const Motion& m = motion_[track];
  const Lane& l = lanes_[m.lane];
  const double s = m.amplitude * std::sin(m.omega * t + m.phase);
  const double v = m.amplitude * m.omega * std::cos(m.omega * t + m.phase);
  return State{l.cx + s * l.ux, l.cy + s * l.uy, v * l.ux, v * l.uy, std::atan2(l.uy, l.ux)};
}

void FullScene::LanePoint(int lane, int p, double out[2]) const {
  const Lane& l = lanes_[lane];
  const double s = -kLaneHalfLength + spacing_ * static_cast<double>(p);
  out[0] = l.cx + s * l.ux;
  out[1] = l.cy + s * l.uy;
}

void FullScene::Fill(double time_s, int targets, scene::SceneInput* s) const {
  static const scene::ObjectType kTypes[] = {scene::ObjectType::kVehicle, scene::ObjectType::kPedestrian,
                                             scene::ObjectType::kCyclist, scene::ObjectType::kBus,
                                             scene::ObjectType::kMotorcyclist};
  s->time_s = time_s;
  s->num_tracks = scene::kMaxTracks;
  for (int i = 0; i < scene::kMaxTracks; ++i) {
    scene::Track& t = s->tracks[i];
    t.id = kFirstTrackId + i;
    t.type = kTypes[i % 5];
    for (int f = 0; f < scene::kHistoryFrames; ++f) {
      const State st = At(i, time_s - scene::kFrameS * (scene::kHistoryFrames - 1 - f));
      t.frames[f] = scene::TrackFrame{st.x, st.y, st.heading, st.vx, st.vy, true};
    }
  }
  s->num_lanes = scene::kMaxLanes;
  for (int m = 0; m < scene::kMaxLanes; ++m) {
    s->lanes[m].id = 50000 + m;
    for (int p = 0; p < scene::kLanePoints; ++p) LanePoint(m, p, s->lanes[m].centerline[p]);
  }
  s->num_targets = targets;
  for (int i = 0; i < targets; ++i) s->target_ids[i] = kFirstTrackId + i;
}

void FullScene::Fill(double time_s, int targets, scene::av1::SceneInput* s) const {
  namespace av1 = scene::av1;
  s->time_s = time_s;
  s->quirks = scene::QuirkMode::kCausal;  // the window only: what an ECU has
  s->num_tracks = scene::kMaxTracks;
  for (int i = 0; i < scene::kMaxTracks; ++i) {
    av1::Track& t = s->tracks[i];
    t.id = kFirstTrackId + i;
    for (int f = 0; f < av1::kHistoryFrames; ++f) {
      const State st = At(i, time_s - av1::kFrameS * (av1::kHistoryFrames - 1 - f));
      t.frames[f] = av1::PointFrame{st.x, st.y, true};
    }
  }
  s->num_lanes = scene::kMaxLanes;
  for (int m = 0; m < scene::kMaxLanes; ++m) {
    s->lanes[m].id = 50000 + m;
    for (int p = 0; p < av1::kLanePoints; ++p) LanePoint(m, p, s->lanes[m].centerline[p]);
  }
  s->num_targets = targets;
  for (int i = 0; i < targets; ++i) s->target_ids[i] = kFirstTrackId + i;
}

void FullScene::Fill(double time_s, int targets, scene::nuscenes::SceneInput* s) const {
  namespace nus = scene::nuscenes;
  s->time_s = time_s;
  s->quirks = scene::QuirkMode::kCausal;
  s->num_tracks = scene::kMaxTracks;
  for (int i = 0; i < scene::kMaxTracks; ++i) {
    nus::Track& t = s->tracks[i];
    t.id = kFirstTrackId + i;
    t.category = i % 6;  // CategoryId's values 0..5
    for (int f = 0; f < nus::kHistoryFrames; ++f) {
      const State st = At(i, time_s - nus::kFrameS * (nus::kHistoryFrames - 1 - f));
      t.frames[f] = nus::TrackFrame{st.x, st.y, st.heading, true};
    }
  }
  s->num_lanes = scene::kMaxLanes;
  for (int m = 0; m < scene::kMaxLanes; ++m) {
    s->lanes[m].id = 50000 + m;
    for (int p = 0; p < nus::kLanePoints; ++p) LanePoint(m, p, s->lanes[m].centerline[p]);
  }
  s->num_targets = targets;
  for (int i = 0; i < targets; ++i) s->target_ids[i] = kFirstTrackId + i;
}

}  // namespace sharp::wcet
