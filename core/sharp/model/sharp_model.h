// SharpModel: the SHARP network (Prutsch et al., CVPR 2026) as a streaming
// step function over the official model tensors of one focal agent.
//
//   SharpModel<Cfg> model;                 // one object of compile-time size: all scratch
//                                          // and Cfg::kMaxStreams stream states; place it in
//                                          // static storage (it is megabytes)
//   Status s = model.Init(blob, panels);   // resolves tensor pointers; the only call that
//                                          // can fail for weight reasons; panels: where the
//                                          // packed weights are (model::WeightPanels)
//   s = model.Step(stream, input, &out);   // one step of one stream
//   model.ResetStream(stream);             // forget the stream's memory
//   model.SetTaskRunner(&runner);          // optional: threads (sharp/parallel.h)
//   s = model.StepMany(requests, n);       // several streams' steps together
//
// Threads: with a TaskRunner of W <= kMaxWorkers workers, Step splits its
// work (encoder chunks, GEMM rows, attention heads, decoder modes) between
// the workers, and StepMany runs different streams' steps on different
// workers (each worker has its own step buffers). Outputs and stream states
// are bit-identical for every W and for Step vs StepMany.
//
// Step order (paper terms): agent encoder, lane encoder, type embeddings,
// [target-centric encoder], + positional embedding, instance-aware context
// streamer, scene encoder, multimodal decoder, auxiliary predictor,
// [trajectory relay], memory write. Bracketed stages run when the stream has
// a previous step (StreamState::has_previous); a stream's first step uses the
// current scene as memory, as the official model does without memory_dict.
//
// Contract of Step:
//   * validates first (statuses kStep*, kInvalidArgument); on ANY error the
//     output and the stream state are left untouched (byte for byte);
//   * computes only over key-valid agents and lanes (capacity-bounded work);
//   * no heap, no exceptions, no locks; deterministic: the same inputs and
//     state give bit-identical outputs and state on every run;
//   * `trace` (optional) receives per-block outputs (sharp/model/step_trace.h);
//     null costs nothing.
// Outputs are in the focal frame of the input (official y_hat, pi,
// y_hat_others); ModelOutput rows of padding agents are zero.
//
// What Step refuses (in this order; see sharp/status.h):
//   kStepNotInitialized, kStepBadStream, kInvalidArgument (null output),
//   kStepBadAgentCount / kStepBadLaneCount (num_agents in [1, kMaxAgents],
//   num_lanes in [1, kMaxLanes]), kStepFocalAgentInvalid (row 0 not key-valid),
//   per key-valid agent: kStepAgentWithoutValidStep, kStepBadAgentType,
//   kStepNonFiniteInput (position/speed diffs at all steps, center, last
//   heading); per key-valid lane: kStepNonFiniteInput (all 20 points, valid
//   or not, center, angle, id); kStepNoValidLane; non-finite origin, theta or
//   timestamp; with a previous step: kStepTimestampNotIncreasing and
//   kStepTimestampGapTooLarge (relay index int(dt / 0.1) - 1 beyond the last
//   predicted step, i.e. dt >= 10.1 s at AV2: the official model would index
//   out of range; ResetStream and step again). Padding rows are never read.
//   After the network, before anything is written: kStepNonFiniteOutput when
//   an output (y_hat, pi, y_hat_others) or the memory to be written (tokens,
//   modes, world-oriented y_hat) holds NaN/Inf. Finite inputs far outside the
//   training range can overflow; then out and the stream stay untouched, so
//   the stream's next step uses its last finite memory. kOk therefore always
//   means finite outputs (probabilities are a softmax of finite logits).
//
// Numerics: every float operation is a fixed IEEE-754 sequence (own
// exp/erf/sin/cos/atan2 in sharp/ops/float_math.h, fixed-order GEMMs and sums),
// so the same binary gives bit-identical outputs for the same inputs, run to
// run and for any worker count. The GEMMs use FMA when the active kernel set
// has it (chosen at run time inside the library, sharp/ops/kernel_set.h; no
// header depends on the application's ISA flags): the FMA sets (AVX2+FMA,
// AVX-512) agree with each other bit for bit, and the SSE2 set differs from
// them by float rounding (docs/determinism.md). Both match the official
// PyTorch model to float rounding (about 1e-5 m on y_hat; tests/python parity).
// Init refuses an application built with value-changing float flags
// (kBuildConfigMismatch, sharp/build_fingerprint.h).
//
// Not thread-safe per object: Step/StepMany on one SharpModel must not run
// concurrently with themselves (streams share the scratch); the model's own
// workers are the TaskRunner's.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "sharp/blob/blob_loader.h"
#include "sharp/blob/layout.generated.h"
#include "sharp/build_fingerprint.h"
#include "sharp/model/agent_encoder.h"
#include "sharp/model/exec.h"
#include "sharp/model/auxiliary_predictor.h"
#include "sharp/model/context_streamer.h"
#include "sharp/model/frame_geometry.h"
#include "sharp/model/lane_encoder.h"
#include "sharp/model/model_io.h"
#include "sharp/model/multimodal_decoder.h"
#include "sharp/model/positional_embedding.h"
#include "sharp/model/scene_encoder.h"
#include "sharp/model/scene_tokens.h"
#include "sharp/model/scratch.h"
#include "sharp/model/step_trace.h"
#include "sharp/model/stream_state.h"
#include "sharp/model/target_centric_encoder.h"
#include "sharp/model/trajectory_relay.h"
#include "sharp/model/type_embedding.h"
#include "sharp/model/weights.h"
#include "sharp/ops/float_math.h"
#include "sharp/ops/gemm.h"
#include "sharp/parallel.h"
#include "sharp/status.h"
#include "sharp/timing_hook.h"

namespace sharp {

namespace detail {
// Cfg::kMaxWorkers when the configuration has it, else 2.
template <class C, class = void>
struct MaxWorkersOf {
  static constexpr int value = 2;
};
template <class C>
struct MaxWorkersOf<C, std::void_t<decltype(C::kMaxWorkers)>> {
  static constexpr int value = C::kMaxWorkers;
};
// Cfg::kMultiAgent when the configuration has it, else false.
template <class C, class = void>
struct MultiAgentOf {
  static constexpr bool value = false;
};
template <class C>
struct MultiAgentOf<C, std::void_t<decltype(C::kMultiAgent)>> {
  static constexpr bool value = C::kMultiAgent;
};
}  // namespace detail

template <class Cfg>
class MultiAgentModel;

template <class Cfg>
class SharpModel {
 public:
  using Input = ModelInput<Cfg>;
  using Output = ModelOutput<Cfg>;
  using State = StreamState<Cfg>;
  using Trace = StepTrace<Cfg>;

  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kA = Cfg::kMaxAgents;
  static constexpr int kL = Cfg::kMaxLanes;
  static constexpr int kS = Cfg::kMaxTokens;
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kT = Cfg::kHistorySteps;
  static constexpr int kP = Cfg::kLanePoints;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr int kStreams = Cfg::kMaxStreams;

  // Most workers of a TaskRunner (SetTaskRunner): each has its own step
  // buffers and GEMM scratch.
  static constexpr int kMaxWorkers = detail::MaxWorkersOf<Cfg>::value;
  static_assert(kMaxWorkers >= 1 && kMaxWorkers <= 64, "1..64 workers");

  // Scratch of one task of the encoders' region (an agent chunk, a lane chunk, the positional embedding).
  static constexpr size_t kEncoderTaskFloats =
      model::MaxOf(model::MaxOf(model::AgentEncoder<Cfg>::kChunkScratchFloats,
                                model::LaneEncoder<Cfg>::kChunkScratchFloats),
                   model::PositionalEmbedding<Cfg>::kScratchFloats);

  // Floats of a step's block scratch: the largest need of any block with kMaxWorkers workers.
  static constexpr size_t kArenaFloats = model::MaxOf(
      model::MaxOf(model::LaneEncoder<Cfg>::kFoldFloats + static_cast<size_t>(kMaxWorkers) * kEncoderTaskFloats,
                   model::TargetCentricEncoder<Cfg>::ScratchFloats(kMaxWorkers)),
      model::MaxOf(model::MaxOf(model::ContextStreamer<Cfg>::ScratchFloats(kMaxWorkers),
                                model::SceneEncoder<Cfg>::ScratchFloats(kMaxWorkers)),
                   model::MaxOf(model::MaxOf(model::MultimodalDecoder<Cfg>::ScratchFloats(kMaxWorkers),
                                             model::AuxiliaryPredictor<Cfg>::ScratchFloats(kMaxWorkers)),
                                model::TrajectoryRelay<Cfg>::ScratchFloats(kMaxWorkers))));

  // Floats of the GEMM weights' packed panels (sharp/ops/gemm.h PackWeights):
  // the size of a WeightPanels buffer.
  static constexpr model::WeightDims kDims{kD,
                                           Cfg::kMlpHidden,
                                           kK,
                                           kTf,
                                           Cfg::kActorTypes,
                                           Cfg::kHistFeatures,
                                           Cfg::kPoseFeatures,
                                           Cfg::kBiasedInteraction,
                                           Cfg::kEncoderDepth,
                                           Cfg::kDecoderDepth,
                                           Cfg::kTargetDepth,
                                           Cfg::kInteractionDepth};
  static constexpr size_t kPackedWeightFloats = model::PackedSharpWeightFloats(kDims);

  // One stream's step in a batch (StepMany); `status` is set by the call.
  struct StepRequest {
    int stream = 0;
    const Input* input = nullptr;
    Output* output = nullptr;
    Status status = Status::kOk;
  };

  static_assert(kS < 32768 && kA < 32768, "token indices are int16");
  static_assert(Cfg::kHeadDim % 16 == 0 || kS <= ops::kGemmMaxK, "attention P*V packing limit");
  static_assert(Cfg::kPoseFeatures == 48, "NeRF of 4 pose values with 6 frequencies");

  SharpModel() {
    for (int i = 0; i < kStreams; ++i) ResetStream(i);
  }
  SharpModel(const SharpModel&) = delete;
  SharpModel& operator=(const SharpModel&) = delete;

  // Resolves every tensor of the network in `blob` (which must outlive the
  // model). kInvalidArgument: blob not loaded; kBlobTensorMissing /
  // kBlobTensorShapeMismatch: a tensor absent or of another size;
  // kBlobConfigMismatch: the blob's biased_interaction differs from Cfg's;
  // kBlobVariantMismatch: a multi-agent blob for a single-agent Cfg or vice versa;
  // kBuildConfigMismatch (checked first): this code was compiled with other
  // float flags than the library (sharp/build_fingerprint.h).
  // `panels` says where the packed weight panels are (model::WeightPanels;
  // the default: none, packed on the fly): kInvalidArgument for a companion
  // that is not loaded, kPackTensorMissing for one without a matrix this
  // model needs, kPackBufferTooSmall for a buffer under kPackedWeightFloats.
  // The model keeps pointers into `blob` (and the companion or buffer), which
  // must outlive it. On failure the model is not initialized (Step refuses).
  // Stream states are not touched.
  // kKernelSetUnsupported: the library's kernel set does not run on this CPU.
  Status Init(const WeightBlob& blob, const model::WeightPanels& panels = model::WeightPanels()) {
    initialized_ = false;
    if (CheckBuildFingerprint() != Status::kOk) return Status::kBuildConfigMismatch;
    if (!blob.loaded()) return Status::kInvalidArgument;
    if (!ops::KernelSetRunnable()) return Status::kKernelSetUnsupported;  // the ops would trap
    // A multi-agent blob carries the consistency module and new_mode_embed.
    if (model::HasMultiAgentTensors(blob) != detail::MultiAgentOf<Cfg>::value) return Status::kBlobVariantMismatch;
    const bool blob_biased =
        blob.tensor(blob::TensorId::scene_interact_inter_blocks_0_id_bias_logit) != nullptr;
    if (blob_biased != Cfg::kBiasedInteraction) {
      return Cfg::kBiasedInteraction ? Status::kBlobTensorMissing : Status::kBlobConfigMismatch;
    }
    model::SharpWeights w;
    const Status s = model::ResolveSharpWeights(blob, kDims, &w);
    if (s != Status::kOk) return s;
    size_t packed = 0;
    if (panels.companion != nullptr) {
      const Status a = model::AttachPackedSharpWeights(blob, *panels.companion, &w);
      if (a != Status::kOk) return a;
    } else if (panels.buffer != nullptr || panels.buffer_floats != 0) {
      if (panels.buffer == nullptr || panels.buffer_floats < kPackedWeightFloats) return Status::kPackBufferTooSmall;
      packed = model::PackSharpWeights(&w, panels.buffer, kPackedWeightFloats);
    }
    packed_used_ = packed;
    w_ = w;
    initialized_ = true;
    return Status::kOk;
  }

  bool initialized() const { return initialized_; }

  // Floats of packed weights Init wrote into a WeightPanels buffer
  // (kPackedWeightFloats; 0 with a companion file or without panels).
  size_t packed_weight_floats() const { return packed_used_; }

  // Threads for Step and StepMany: `runner` (which must outlive its use) with
  // 1..kMaxWorkers workers, or null for serial (the default).
  // kInvalidArgument (and no change) for more workers than kMaxWorkers.
  Status SetTaskRunner(TaskRunner* runner) {
    if (runner != nullptr && (runner->workers() < 1 || runner->workers() > kMaxWorkers)) {
      return Status::kInvalidArgument;
    }
    runner_ = runner;
    return Status::kOk;
  }
  TaskRunner* task_runner() const { return runner_; }

  // Per-block timing marks (sharp/timing_hook.h): every model step reports
  // its blocks to `hook` (mark null: off, the default).
  void SetTimingHook(const TimingHook& hook) { hook_ = hook; }
  const TimingHook& timing_hook() const { return hook_; }

  // Forgets the stream's memory: the next Step is that stream's first. Out of
  // range streams are ignored.
  void ResetStream(int stream) {
    if (stream < 0 || stream >= kStreams) return;
    std::memset(static_cast<void*>(&streams_[stream]), 0, sizeof(State));
  }

  // Read access to a stream's memory (null when out of range).
  const State* stream_state(int stream) const {
    return stream >= 0 && stream < kStreams ? &streams_[stream] : nullptr;
  }

  // One step of `stream` (see the contract above).
  Status Step(int stream, const Input& in, Output* out, Trace* trace = nullptr) {
    if (!initialized_) return Status::kStepNotInitialized;
    if (stream < 0 || stream >= kStreams) return Status::kStepBadStream;
    if (out == nullptr) return Status::kInvalidArgument;
    State& state = streams_[stream];
    const Status valid = Validate(in, state);
    if (valid != Status::kOk) return valid;
    return Run(in, state, out, trace, ctx_[0], StepExec());
  }

  // The steps of n requests, each exactly as Step(r.stream, *r.input,
  // r.output) would do it (same checks, same bits), different streams on
  // different workers. Each request gets its status; returns kOk when all
  // succeeded, else the first failing request's status. kInvalidArgument
  // (nothing run, statuses untouched): n < 0, requests null with n > 0, or
  // one stream in two requests.
  Status StepMany(StepRequest* requests, int n) {
    if (n < 0 || (n > 0 && requests == nullptr)) return Status::kInvalidArgument;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < i; ++j) {
        if (requests[i].stream == requests[j].stream) return Status::kInvalidArgument;
      }
    }
    int runnable = 0;
    for (int i = 0; i < n; ++i) {
      StepRequest& r = requests[i];
      if (!initialized_) {
        r.status = Status::kStepNotInitialized;
      } else if (r.stream < 0 || r.stream >= kStreams) {
        r.status = Status::kStepBadStream;
      } else if (r.input == nullptr || r.output == nullptr) {
        r.status = Status::kInvalidArgument;
      } else {
        r.status = Validate(*r.input, streams_[r.stream]);
      }
      if (r.status == Status::kOk) ++runnable;
    }
    const bool across = runner_ != nullptr && runner_->workers() > 1 && runnable > 1;
    if (!across) {
      for (int i = 0; i < n; ++i) {
        StepRequest& r = requests[i];
        if (r.status == Status::kOk) r.status = Run(*r.input, streams_[r.stream], r.output, nullptr, ctx_[0], StepExec());
      }
    } else {
      struct Batch {
        SharpModel* self;
        StepRequest* requests;
        int order[64];
      };
      // Runnable requests in order, 64 per parallel round.
      Batch b{this, requests, {}};
      for (int i0 = 0; i0 < n;) {
        int count = 0;
        for (; i0 < n && count < 64; ++i0) {
          if (requests[i0].status == Status::kOk) b.order[count++] = i0;
        }
        runner_->ParallelFor(
            count,
            [](void* ctx, int task, int worker) {
              Batch* bt = static_cast<Batch*>(ctx);
              StepRequest& r = bt->requests[bt->order[task]];
              model::Exec ex;
              ex.gemm = &bt->self->gemm_[worker];
              r.status =
                  bt->self->Run(*r.input, bt->self->streams_[r.stream], r.output, nullptr, bt->self->ctx_[worker], ex);
            },
            &b);
      }
    }
    for (int i = 0; i < n; ++i) {
      if (requests[i].status != Status::kOk) return requests[i].status;
    }
    return Status::kOk;
  }

 private:
  // The multi-agent model runs its rows through Validate and Run.
  template <class>
  friend class MultiAgentModel;

  static bool Finite(float v) { return std::isfinite(v); }

  static bool AllFinite(const float* p, int n) {
    for (int i = 0; i < n; ++i) {
      if (!Finite(p[i])) return false;
    }
    return true;
  }

  static Status Validate(const Input& in, const State& state) {
    if (in.num_agents < 1 || in.num_agents > kA) return Status::kStepBadAgentCount;
    if (in.num_lanes < 1 || in.num_lanes > kL) return Status::kStepBadLaneCount;
    if (!in.x_key_valid_mask[0]) return Status::kStepFocalAgentInvalid;
    for (int r = 0; r < in.num_agents; ++r) {
      if (!in.x_key_valid_mask[r]) continue;
      bool any = false;
      for (int t = 0; t < kT; ++t) any = any || in.x_valid_mask[r][t];
      if (!any) return Status::kStepAgentWithoutValidStep;
      if (in.x_type[r] < 0 || in.x_type[r] >= Cfg::kActorTypes) return Status::kStepBadAgentType;
      if (!AllFinite(&in.x_positions_diff[r][0][0], kT * 2) ||
          (Cfg::kHasSpeedFeature && !AllFinite(in.x_velocity_diff[r], kT)) || !AllFinite(in.x_centers[r], 2) ||
          !Finite(in.x_angles[r][Cfg::kAngleSteps - 1])) {
        return Status::kStepNonFiniteInput;
      }
    }
    bool any_lane = false;
    for (int r = 0; r < in.num_lanes; ++r) {
      if (!in.lane_key_valid_mask[r]) continue;
      any_lane = true;
      if (!AllFinite(&in.lane_positions[r][0][0], kP * 2) || !AllFinite(in.lane_centers[r], 2) ||
          !Finite(in.lane_angles[r]) || !Finite(in.lane_ids[r])) {
        return Status::kStepNonFiniteInput;
      }
    }
    if (!any_lane) return Status::kStepNoValidLane;
    if (!AllFinite(in.origin, 2) || !Finite(in.theta) || !Finite(in.timestamp)) return Status::kStepNonFiniteInput;
    if (state.has_previous) {
      const float dt = in.timestamp - state.timestamp;
      if (!(dt > 0.0f)) return Status::kStepTimestampNotIncreasing;
      // relay index int(dt / frame_rate) - 1 must be a step of the previous prediction.
      if (!(dt / Cfg::kFrameRate < static_cast<float>(kTf + 1))) return Status::kStepTimestampGapTooLarge;
    }
    return Status::kOk;
  }

  // The per-step buffers of one worker's step.
  struct Context {
    model::SceneTokens<Cfg> tokens;
    alignas(64) float x[kS][kD];
    alignas(64) float pos[kS][kD];
    model::TargetSets<Cfg> sets;
    float previous[kK][2 * kTf];
    float modes[kK][kD];
    float y_hat[kK][2 * kTf];
    float pi[kK];
    float others[kA][2 * kTf];
    alignas(64) float arena[kArenaFloats];
  };

  // Step's execution: the runner's workers (each with its GEMM scratch), or serial.
  model::Exec StepExec() {
    model::Exec ex;
    if (runner_ != nullptr && runner_->workers() > 1) {
      ex.runner = runner_;
      ex.workers = runner_->workers();
    }
    ex.gemm = gemm_;
    return ex;
  }

  // Agent encoder, lane encoder and positional embedding as one set of tasks
  // (agent chunks, the positional embedding, lane chunks), after the lane
  // encoder's folded weights (arena start; the tasks' scratch follows).
  static void Encode(const model::SharpWeights& w, const Input& in, model::SceneTokens<Cfg>& tok, float* pos,
                     float* arena, const model::Exec& ex) {
    using AgentEnc = model::AgentEncoder<Cfg>;
    using LaneEnc = model::LaneEncoder<Cfg>;
    const int na = tok.num_agents, nl = tok.num_lanes;
    const int agent_chunks = AgentEnc::Chunks(na);
    const int lane_chunks = LaneEnc::Chunks(nl);
    float* fold = arena;
    float* tasks = arena + LaneEnc::kFoldFloats;
    if (nl > 0) LaneEnc::Fold(w.lane_embed, fold, tasks, ex.gemm);
    auto task = [&](int t, int wk) {
      model::Scratch s(tasks + static_cast<size_t>(wk) * kEncoderTaskFloats, kEncoderTaskFloats);
      const model::Exec serial = ex.Serial(wk);
      if (t < agent_chunks) {
        AgentEnc::Chunk(w, in, tok.row, na, t, &tok.embed[0][0], s, serial);
      } else if (t == agent_chunks) {
        model::PositionalEmbedding<Cfg>::Forward(w.pos_embed, tok.center, tok.angle, na + nl, pos, s, serial.gemm);
      } else {
        LaneEnc::Chunk(w, in, tok.row + na, nl, t - agent_chunks - 1, fold, &tok.embed[na][0], s, serial);
      }
    };
    ex.For(agent_chunks + 1 + lane_chunks, task);
  }

  // mode_queries: the decoder's initial queries (null: mode_embed); see MultiAgentModel.
  // kStepNonFiniteOutput (out and state untouched) when the network overflowed.
  Status Run(const Input& in, State& state, Output* out, Trace* trace, Context& c, const model::Exec& ex,
             const float* mode_queries = nullptr) {
    const Marker mark{hook_, static_cast<int>(&state - streams_), static_cast<int>(&c - ctx_)};
    mark(TimedBlock::kModelStep, false);
    const Status s = RunBlocks(in, state, out, trace, c, ex, mode_queries, mark);
    mark(TimedBlock::kModelStep, true);
    return s;
  }

  // Marks of one model step (a no-op without a hook).
  struct Marker {
    const TimingHook& hook;
    int stream;
    int worker;
    void operator()(TimedBlock b, bool end) const { detail::Mark(hook, b, end, -1, stream, worker); }
  };

  Status RunBlocks(const Input& in, State& state, Output* out, Trace* trace, Context& c, const model::Exec& ex,
                   const float* mode_queries, const Marker& mark) {
    model::Scratch arena(c.arena, kArenaFloats);
    ops::GemmScratch* gs = ex.gemm;
    model::SceneTokens<Cfg>& tok = c.tokens;

    // Compact token axis: valid agents (focal first), then valid lanes.
    int na = 0, nl = 0;
    for (int r = 0; r < in.num_agents; ++r) {
      if (!in.x_key_valid_mask[r]) continue;
      tok.row[na] = static_cast<int16_t>(r);
      tok.source[na] = static_cast<int16_t>(r);
      tok.center[na][0] = in.x_centers[r][0];
      tok.center[na][1] = in.x_centers[r][1];
      tok.angle[na] = in.x_angles[r][Cfg::kAngleSteps - 1];
      tok.id[na] = static_cast<float>(in.agent_ids[r]);
      ++na;
    }
    for (int r = 0; r < in.num_lanes; ++r) {
      if (!in.lane_key_valid_mask[r]) continue;
      const int i = na + nl;
      tok.row[i] = static_cast<int16_t>(r);
      tok.source[i] = static_cast<int16_t>(in.num_agents + r);
      tok.center[i][0] = in.lane_centers[r][0];
      tok.center[i][1] = in.lane_centers[r][1];
      tok.angle[i] = in.lane_angles[r];
      tok.id[i] = in.lane_ids[r];
      ++nl;
    }
    tok.num_agents = na;
    tok.num_lanes = nl;
    const int n = na + nl;
    if (trace != nullptr) BeginTrace(in, trace);

    // Encoders, positional embedding, type embeddings.
    mark(TimedBlock::kEncoders, false);
    Encode(w_, in, tok, &c.pos[0][0], c.arena, ex);
    if (trace != nullptr) {
      for (int i = 0; i < na; ++i) std::memcpy(trace->agent_encoder[tok.row[i]], tok.embed[i], sizeof(float) * kD);
      for (int i = na; i < n; ++i) std::memcpy(trace->lane_encoder[tok.row[i]], tok.embed[i], sizeof(float) * kD);
    }
    for (int i = 0; i < na; ++i) model::AddActorTypeEmbedding(w_, kD, in.x_type[tok.row[i]], tok.embed[i]);
    for (int i = na; i < n; ++i) model::AddLaneTypeEmbedding(w_, kD, tok.embed[i]);
    mark(TimedBlock::kEncoders, true);
    if (trace != nullptr) {
      ScatterTokens(tok, &tok.embed[0][0], &trace->tokens[0][0]);
      ScatterTokens(tok, &c.pos[0][0], &trace->pos_embed[0][0]);
    }

    // Memory read: previous predictions in this frame, memory pose, target-centric sets.
    const bool has_prev = state.has_previous;
    float pose[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    if (has_prev) {
      const int idx = model::RelayIndex(in.timestamp, state.timestamp, Cfg::kFrameRate);
      model::ReprojectPrevious(&state.glo_y_hat[0][0][0], kK, kTf, idx, in.theta, &c.previous[0][0]);
      model::MemoryPose(in.timestamp, in.theta, in.origin, state.timestamp, state.theta, state.origin, pose);
      mark(TimedBlock::kTargetCentricEncoder, false);
      model::TargetCentricEncoder<Cfg>::Forward(w_, tok, &c.previous[0][0], &c.sets, arena, ex);
      mark(TimedBlock::kTargetCentricEncoder, true);
      if (trace != nullptr) {
        trace->has_previous = true;
        trace->relay_index = idx;
        std::memcpy(trace->memory_pose, pose, sizeof pose);
        std::memcpy(trace->previous_y_hat, c.previous, sizeof c.previous);
        for (int k = 0; k < kK; ++k) {
          trace->target_count[k] = c.sets.count[k];
          for (int j = 0; j < c.sets.count[k]; ++j) trace->target_members[k][j] = tok.source[c.sets.member[k][j]];
          std::memcpy(trace->target_sets[k], c.sets.feat[k],
                      sizeof(float) * static_cast<size_t>(c.sets.count[k]) * kD);
        }
      }
    }

    // x = tokens + pos_embed, then the context streamer.
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < kD; ++j) c.x[i][j] = tok.embed[i][j] + c.pos[i][j];
    }
    model::StreamerMemory memory;
    if (has_prev) {
      memory.tokens = &state.x_encoder[0][0];
      memory.ids = state.ids;
      memory.count = state.num_tokens;
      memory.num_agents = state.num_agents;
    }
    mark(TimedBlock::kContextStreamer, false);
    model::ContextStreamer<Cfg>::Forward(w_, &c.x[0][0], tok.id, na, nl, memory, pose, arena, ex);
    mark(TimedBlock::kContextStreamer, true);
    if (trace != nullptr) ScatterTokens(tok, &c.x[0][0], &trace->streamed[0][0]);

    // Scene encoder.
    mark(TimedBlock::kSceneEncoder, false);
    model::SceneEncoder<Cfg>::Forward(w_, &c.x[0][0], n, arena, ex);
    mark(TimedBlock::kSceneEncoder, true);
    if (trace != nullptr) ScatterTokens(tok, &c.x[0][0], &trace->scene_encoded[0][0]);

    // Decoder and auxiliary predictor.
    mark(TimedBlock::kMultimodalDecoder, false);
    model::MultimodalDecoder<Cfg>::Forward(w_, &c.x[0][0], n, has_prev ? &c.sets : nullptr, &c.modes[0][0],
                                           &c.y_hat[0][0], c.pi, arena, ex, mode_queries);
    mark(TimedBlock::kMultimodalDecoder, true);
    if (trace != nullptr) {
      std::memcpy(trace->decoder_modes, c.modes, sizeof c.modes);
      std::memcpy(trace->y_hat_decoder, c.y_hat, sizeof c.y_hat);
      std::memcpy(trace->pi_decoder, c.pi, sizeof c.pi);
    }
    mark(TimedBlock::kAuxiliaryPredictor, false);
    if (na > 1) model::AuxiliaryPredictor<Cfg>::Forward(w_, &c.x[1][0], na - 1, &c.others[0][0], arena, gs);
    mark(TimedBlock::kAuxiliaryPredictor, true);

    // Trajectory relay.
    if (has_prev) {
      mark(TimedBlock::kTrajectoryRelay, false);
      model::TrajectoryRelay<Cfg>::Forward(w_, &c.modes[0][0], &c.y_hat[0][0], &state.x_mode[0][0],
                                           &c.previous[0][0], pose, arena, ex);
      mark(TimedBlock::kTrajectoryRelay, true);
    }
    if (trace != nullptr) std::memcpy(trace->modes_relayed, c.modes, sizeof c.modes);

    mark(TimedBlock::kOutputs, false);
    // Finite-output check before anything is written: an overflow (inputs far
    // outside what the model was trained on) must neither reach the caller as
    // kOk nor poison the stream's memory. The previous predictions are no
    // longer needed: their buffer takes the world-oriented memory trajectories.
    model::WorldOriented(&c.y_hat[0][0], kK * kTf, in.theta, &c.previous[0][0]);
    if (!AllFinite(&c.y_hat[0][0], kK * 2 * kTf) || !AllFinite(c.pi, kK) || !AllFinite(&c.modes[0][0], kK * kD) ||
        !AllFinite(&c.previous[0][0], kK * 2 * kTf) || !AllFinite(&c.x[0][0], n * kD) ||
        !AllFinite(&c.others[0][0], (na - 1) * 2 * kTf)) {
      mark(TimedBlock::kOutputs, true);
      return Status::kStepNonFiniteOutput;
    }

    // Outputs.
    std::memcpy(out->y_hat, c.y_hat, sizeof out->y_hat);
    std::memcpy(out->pi, c.pi, sizeof out->pi);
    float m = c.pi[0];
    for (int k = 1; k < kK; ++k) m = c.pi[k] > m ? c.pi[k] : m;
    float sum = 0.0f;
    for (int k = 0; k < kK; ++k) {
      out->probability[k] = ops::ExpF(c.pi[k] - m);
      sum = sum + out->probability[k];
    }
    for (int k = 0; k < kK; ++k) out->probability[k] = out->probability[k] / sum;
    std::memset(out->y_hat_others, 0, sizeof out->y_hat_others);
    for (int i = 1; i < na; ++i) {
      std::memcpy(out->y_hat_others[tok.row[i] - 1], c.others[i - 1], sizeof(float) * 2 * kTf);
    }
    out->num_others = in.num_agents - 1;

    // Memory write.
    state.has_previous = true;
    state.num_tokens = n;
    state.num_agents = na;
    state.origin[0] = in.origin[0];
    state.origin[1] = in.origin[1];
    state.theta = in.theta;
    state.timestamp = in.timestamp;
    std::memcpy(state.ids, tok.id, sizeof(float) * n);
    std::memcpy(state.source_index, tok.source, sizeof(int16_t) * n);
    std::memcpy(state.x_mode, c.modes, sizeof state.x_mode);
    std::memcpy(state.glo_y_hat, c.previous, sizeof state.glo_y_hat);
    std::memcpy(state.x_encoder, c.x, sizeof(float) * static_cast<size_t>(n) * kD);
    // Bytes past the stored tokens are zero, so equal memories compare equal.
    if (n < kS) {
      std::memset(state.ids + n, 0, sizeof(float) * (kS - n));
      std::memset(state.source_index + n, 0, sizeof(int16_t) * (kS - n));
      std::memset(&state.x_encoder[n][0], 0, sizeof(float) * static_cast<size_t>(kS - n) * kD);
    }
    mark(TimedBlock::kOutputs, true);
    return Status::kOk;
  }

  static void BeginTrace(const Input& in, Trace* trace) {
    std::memset(static_cast<void*>(trace), 0, sizeof(Trace));
    trace->num_agents = in.num_agents;
    trace->num_lanes = in.num_lanes;
    for (int r = 0; r < in.num_agents; ++r) trace->token_valid[r] = in.x_key_valid_mask[r];
    for (int r = 0; r < in.num_lanes; ++r) trace->token_valid[in.num_agents + r] = in.lane_key_valid_mask[r];
  }

  // Compact rows -> official token rows.
  static void ScatterTokens(const model::SceneTokens<Cfg>& tok, const float* compact, float* official) {
    for (int i = 0; i < tok.count(); ++i) {
      std::memcpy(official + static_cast<size_t>(tok.source[i]) * kD, compact + static_cast<size_t>(i) * kD,
                  sizeof(float) * kD);
    }
  }

  model::SharpWeights w_{};
  bool initialized_ = false;
  TaskRunner* runner_ = nullptr;
  TimingHook hook_{};
  size_t packed_used_ = 0;
  State streams_[kStreams];
  Context ctx_[kMaxWorkers];
  ops::GemmScratch gemm_[kMaxWorkers];
};

}  // namespace sharp
