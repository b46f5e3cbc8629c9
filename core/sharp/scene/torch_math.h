// Float32 functions that give the same bits as the official Python pipeline.
//
// The official preprocessing (src/datamodules/av2_dataset.py) runs on PyTorch's
// CPU kernels. Where a result is decided by the last bit (the frame rotation
// of every position, the 150 m lane box, the 5 m outlier rule), this library
// must compute exactly what those kernels compute. These are the primitives
// (each described at its declaration below).
//
// The algorithms are those of SLEEF 3.5.1 (Naoki Shibata and contributors,
// Boost Software License 1.0, https://sleef.org), re-implemented here for
// scalars. Everything is plain IEEE float arithmetic with explicit std::fma;
// the core is compiled with -ffp-contract=off, so the compiler fuses nothing
// else. No heap, no state, thread-safe.
#pragma once

namespace sharp {
namespace scene {
namespace torch_math {

// Sin, Cos: torch.sin / torch.cos of float32 on an AVX2 / AVX-512 / NEON
// build, SLEEF's 1.0-ULP single-precision sinf/cosf (the FMA variant,
// Sleef_{sin,cos}f8_u10). std::sin/std::cos differ from it in about 10 % of
// arguments (1 ULP).
// Atan2: SLEEF's 1.0-ULP atan2f (Sleef_atan2f8_u10), what torch.atan2 uses
// for whole 16-element blocks of a contiguous tensor (torch uses the C
// library's atan2f for the last n % 16 elements).
// Verified bit for bit against libsleef 3.5.1's Sleef_{sin,cos}f8_u10avx2 on
// every float with |x| < 125 (2.25e9 values) and Sleef_atan2f8_u10avx2 on
// 5.4e8 random pairs (one-off check); the test suite checks them against
// torch's own outputs (torch_math_cases.npz). Arguments must satisfy
// |x| < 125 for Sin and Cos (SLEEF switches to a table-driven reduction
// above that); the callers check this.

// Largest |x| (exclusive) that Sin and Cos accept: 125.
constexpr float kTrigArgLimit = 125.0f;

float Sin(float x);    // requires |x| < kTrigArgLimit (else returns NaN)
float Cos(float x);    // requires |x| < kTrigArgLimit (else returns NaN)
float Atan2(float y, float x);  // all inputs, IEEE special cases as SLEEF

}  // namespace torch_math
}  // namespace scene
}  // namespace sharp
