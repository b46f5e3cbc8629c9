// Per-block timing hook, for WCET profiling with the integrator's clock.
//
// The core never reads a clock (it has no OS). An integrator that wants
// per-block times hands the engine a TimingHook; the engine calls
// hook.mark(ctx, mark) at the start and at the end of every block of a step,
// on the thread that runs the block, and the callback reads whatever clock
// the ECU has (a cycle counter, a trace port) and records. Without a hook
// (mark == null, the default) each block boundary costs one well-predicted
// branch, about 40 per target step: nothing measurable (docs/integration.md
// gives the instruction counts).
//
// The callback runs inside the step: it must not call the engine, should be
// short and bounded, and, when the engine has a TaskRunner with several
// workers, must be safe to call from several threads at once (`worker` says
// which: e.g. one record buffer per worker). Marks never change results.
#pragma once

#include <cstdint>

namespace sharp {

enum class TimedBlock : uint8_t {
  // World-frame engines (engine_core.h): the first two in both, the rest WorldEngine's.
  kWorldStep = 0,        // a whole Step, validation included
  kPrepareScene = 1,     // scene checks and the per-step track table
  kPreprocessTarget = 2, // one target's model input (row = its result row)
  kTargetBatch = 3,      // the model steps of a batch of targets (StepMany)
  kWorldFrame = 4,       // one target's outputs to the world frame
  // One model step of one stream (sharp_model.h), in order.
  kModelStep = 10,       // the whole model step
  kEncoders = 11,        // token axis, agent and lane encoders, positional and type embeddings
  kTargetCentricEncoder = 12,  // memory read (previous predictions, memory pose) and the target sets
  kContextStreamer = 13,       // tokens + positional embedding, then the streamer
  kSceneEncoder = 14,
  kMultimodalDecoder = 15,
  kAuxiliaryPredictor = 16,
  kTrajectoryRelay = 17,
  kOutputs = 18,         // finite checks, outputs, memory write
  // Multi-agent model (multi_agent_model.h).
  kConsistencyModule = 20,
};

struct TimingMark {
  TimedBlock block;
  bool end;        // false: the block starts; true: it has ended
  int32_t row;     // world engines: the target's result row; -1 where none
  int32_t stream;  // model blocks: the model stream; -1 where none
  int32_t worker;  // the TaskRunner worker running the block (0: the caller)
};

struct TimingHook {
  void (*mark)(void* ctx, const TimingMark& mark) = nullptr;
  void* ctx = nullptr;
};

// Stable name ("kSceneEncoder"); never null.
inline const char* TimedBlockName(TimedBlock b) {
  switch (b) {
    case TimedBlock::kWorldStep: return "kWorldStep";
    case TimedBlock::kPrepareScene: return "kPrepareScene";
    case TimedBlock::kPreprocessTarget: return "kPreprocessTarget";
    case TimedBlock::kTargetBatch: return "kTargetBatch";
    case TimedBlock::kWorldFrame: return "kWorldFrame";
    case TimedBlock::kModelStep: return "kModelStep";
    case TimedBlock::kEncoders: return "kEncoders";
    case TimedBlock::kTargetCentricEncoder: return "kTargetCentricEncoder";
    case TimedBlock::kContextStreamer: return "kContextStreamer";
    case TimedBlock::kSceneEncoder: return "kSceneEncoder";
    case TimedBlock::kMultimodalDecoder: return "kMultimodalDecoder";
    case TimedBlock::kAuxiliaryPredictor: return "kAuxiliaryPredictor";
    case TimedBlock::kTrajectoryRelay: return "kTrajectoryRelay";
    case TimedBlock::kOutputs: return "kOutputs";
    case TimedBlock::kConsistencyModule: return "kConsistencyModule";
  }
  return "unknown";
}

namespace detail {
// One mark if a hook is set (the only cost when it is not: this branch).
inline void Mark(const TimingHook& h, TimedBlock b, bool end, int row, int stream, int worker) {
  if (h.mark != nullptr) h.mark(h.ctx, TimingMark{b, end, row, stream, worker});
}
}  // namespace detail

}  // namespace sharp
