// StepClock: the world-frame engines' stream clock (the time of the previous
// accepted step) and its fault rules (engine_core.h uses it for both engines).
//
// A step at time_s is refused, and the clock does not move, when it is not
// strictly after the previous accepted step, in double or in the float32
// timestamp the model sees (kStepTimestampNotIncreasing), or when it is more
// than max_time_jump_s after it (kEngineClockJump). Why: a slot's memory lives
// at most the horizon (10 s on AV2), so a jump of a minute is no gap between
// observations but a clock fault; refusing it lets the next true step
// continue as if the glitch never came. After a REAL discontinuity every step
// is refused the same way: call the engine's Reset() and step again. The
// plausible range of time_s itself is PrepareScene's (kSceneTimeOutOfRange).
#pragma once

#include <cstdint>

#include "sharp/status.h"

namespace sharp::engine {

// Default of the engines' max_time_jump_s (options): six times the longest retention.
inline constexpr double kDefaultMaxTimeJumpS = 60.0;

class StepClock {
 public:
  void Reset() {
    has_previous_ = 0;
    previous_s_ = 0.0;
    previous_f_ = 0.0f;
  }

  // kOk when a step at time_s (time_f = float32(time_s)) may be accepted.
  Status Check(double time_s, float time_f, double max_jump_s) const {
    if (!has_previous_) return Status::kOk;
    if (!(time_s > previous_s_ && time_f > previous_f_)) return Status::kStepTimestampNotIncreasing;
    if (!(time_s - previous_s_ <= max_jump_s)) return Status::kEngineClockJump;
    return Status::kOk;
  }

  // An accepted step.
  void Advance(double time_s, float time_f) {
    has_previous_ = 1;
    previous_s_ = time_s;
    previous_f_ = time_f;
  }

  bool has_previous() const { return has_previous_ != 0; }
  double previous_s() const { return previous_s_; }

 private:
  int32_t has_previous_ = 0;
  double previous_s_ = 0.0;
  float previous_f_ = 0.0f;
};

}  // namespace sharp::engine
