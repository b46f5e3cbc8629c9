// The full-capacity scene sharp_wcet steps: every track (scene::kMaxTracks)
// and every lane segment (scene::kMaxLanes) valid in every frame, all within
// 12.75 m of one point, so every track passes every target's radius and
// lane-outlier rules and every lane its box (each target keeps its nearest
// kMaxAgents / kMaxLanes: the preprocessing's largest work), and every token
// is within 25.5 m of every target (inside the 30 m target radius wherever a
// mode's endpoint lies within 4.5 m of the target). Tracks move back and
// forth along their lanes (bounded, smooth, at most 4.2 m/s), so a stream of
// steps 1 s apart is a plausible one with new values every step.
#pragma once

#include "sharp/scene/scene_input.h"
#include "sharp/scene/scene_input_av1.h"
#include "sharp/scene/scene_input_nuscenes.h"

namespace sharp::wcet {

class FullScene {
 public:
  // lane_points: the dataset's centerline points (AV2, nuScenes 20; AV1 10).
  explicit FullScene(int lane_points);

  // The window ending at time_s; targets: the first `targets` tracks (ids
  // kFirstTrackId, +1, ...). Writes every field the engine reads.
  void Fill(double time_s, int targets, scene::SceneInput* s) const;
  void Fill(double time_s, int targets, scene::av1::SceneInput* s) const;
  void Fill(double time_s, int targets, scene::nuscenes::SceneInput* s) const;

  static constexpr int kFirstTrackId = 1000;
  // One line for the CSV header.
  static const char* Description();

 private:
  struct Lane {
    double cx, cy;  // centre, world frame
    double ux, uy;  // unit direction
  };
  struct Motion {
    int lane;
    double amplitude, omega, phase;  // offset along the lane: amplitude * sin(omega * t + phase)
  };
  struct State {
    double x, y, vx, vy, heading;
  };
  State At(int track, double t) const;
  void LanePoint(int lane, int p, double out[2]) const;

  double spacing_;
  Lane lanes_[scene::kMaxLanes];
  Motion motion_[scene::kMaxTracks];
};

}  // namespace sharp::wcet
