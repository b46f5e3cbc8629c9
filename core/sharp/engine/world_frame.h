// Focal frame -> world frame for the engine's outputs.
//
// The model predicts in the focal frame of its input: local = (world - origin)
// @ R(theta), R = [[cos, -sin], [sin, cos]] (row vectors), with origin and
// theta the float32 values the preprocessing used. FocalToWorld is the
// inverse, evaluated in double from the float32 model outputs in a fixed
// order with the library's own cos/sin (ops::SinCosD, never libm):
// deterministic, bit-identical on every run and with every C library, and
// within 1e-12 m of the exact inverse. The formula, the `base` point of each
// output and the precision: the comment above FocalToWorld below;
// docs/determinism.md (the world-frame engines).
// Pure function: no heap, no state, thread-safe.
#pragma once

namespace sharp::engine {

// xy [n x 2] focal-frame floats relative to `base` (null: the origin) ->
// out [n x 2] world-frame doubles:
//
//   c, s = cos, sin of theta in double: ops::SinCosD (float_math.h), the
//          library's own fixed operation sequence (never libm), within
//          4e-16 of the exact values
//   u = double(base_x) + double(x), v = double(base_y) + double(y)
//   X = double(origin_x) + (c * u - s * v)
//   Y = double(origin_y) + (s * u + c * v)
//
// in exactly this order (the core is compiled with -ffp-contract=off, so no
// fused multiply-add changes the rounding). Why SinCosD and not float32
// sin/cos of theta: ops::SinCosF rounds to float (up to 6e-8 relative, 6e-6 m
// at 100 m); the double values keep the conversion's own error at ~1e-13 m
// (tests/cpp/test_hardening_world_frame.cpp: <= 1e-12 m against libm's
// cos/sin of double(theta)). `base` is the point the outputs are relative
// to, in the focal frame:
//   * y_hat (the target's K modes): positions relative to the origin, base 0;
//   * y_hat_others: the official model is trained on each other agent's
//     future positions minus ITS OWN position at the current frame (the
//     dataset's `target - pos_ctr`, axes of the focal frame), so base is that
//     agent's x_centers row (its current position in the focal frame).
//
// Precision: double arithmetic and SinCosD add < 1e-12 m; what is left is the
// float32 of the model itself (an output of 100 m carries ~4e-6 m of
// rounding) and the float32 origin: the prediction is relative to
// float32(position), which the official pipeline uses too (|x| ~ 4,000 m
// rounds by up to 2.4e-4 m). The preprocessing rotated with float32 sin/cos
// (torch_math.h, <= 1 ulp), so this exact inverse differs from inverting that
// float rotation by <= 1.2e-7 relative (1.2e-5 m at 100 m from the agent).
void FocalToWorld(const float* xy, int n, const float origin[2], float theta, double* out,
                  const float* base = nullptr);

}  // namespace sharp::engine
