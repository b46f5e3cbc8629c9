// Frame arithmetic between consecutive steps of a stream, in float32 with the
// official evaluation order (the relay index is a float32 division truncated
// to an integer, so a different order could move it by one step).
//
//   rotation R(theta) = [[cos, -sin], [sin, cos]]; local = world @ R (row vectors)
//   RelayIndex   int((t - t_mem) / frame_rate) - 1, clamped at 0
//   WrapAngle    (a + pi) floor-mod 2 pi - pi (Python's %, not C's fmod)
//   MemoryPose   [t - t_mem, wrap(theta - theta_mem), origin - origin_mem]
//                (world-frame origin difference)
//   ReprojectPrevious  previous predictions (world-oriented, relative to the
//                previous origin) -> current frame, each mode's own point at
//                the relay index becoming the origin
//   WorldOriented  predictions @ R^-1 (the inverse, as the official code takes it)
#pragma once

namespace sharp::model {

int RelayIndex(float timestamp, float memory_timestamp, float frame_rate);

float WrapAngle(float a);

void MemoryPose(float timestamp, float theta, const float origin[2], float memory_timestamp, float memory_theta,
                const float memory_origin[2], float pose[4]);

// glo [modes x steps x 2] -> out [modes x steps x 2] (may not alias).
void ReprojectPrevious(const float* glo, int modes, int steps, int index, float theta, float* out);

// y [points x 2] in the frame of `theta` -> out [points x 2] world-oriented (may alias).
void WorldOriented(const float* y, int points, float theta, float* out);

}  // namespace sharp::model
