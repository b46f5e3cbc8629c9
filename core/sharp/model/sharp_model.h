// SharpModel: the SHARP network (Prutsch et al., CVPR 2026) as a streaming
// step function over the official model tensors of one focal agent.
//
//   SharpModel<Cfg> model;                 // compile-time size (megabytes): static storage
//   Status s = model.Init(blob, panels);   // resolves the weights; the only weight check
//   s = model.Step(stream, input, &out);   // one step of one stream
//   s = model.StepMany(requests, n);       // several streams' steps, one per worker
//
// Contract: a refused step leaves the output and the stream state untouched
// (statuses and their order: docs/robustness.md); kOk means finite outputs.
// No heap, no exceptions, no locks; not thread-safe per object (the model's
// own workers are the TaskRunner's). Bit-identical for every worker count
// and for Step vs StepMany (docs/determinism.md). The forward pass is one
// stage per paper block (Forward below); docs/architecture.md walks it.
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
#include "sharp/model/output_checks.h"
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
// NOLINTNEXTLINE(cppcoreguidelines-special-member-functions): copy deleted; the implicit destructor is right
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
      model::MaxOf(model::LaneEncoder<Cfg>::kFoldFloats + model::MaxOf(static_cast<size_t>(kMaxWorkers) * kEncoderTaskFloats,
                                                                        model::LaneEncoder<Cfg>::kFoldTempFloats),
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

  // Resolves every tensor of the network in `blob`; `panels` says where the
  // packed weight panels of a plain blob are (model::WeightPanels; default:
  // packed on the fly); the single-file panel form brings its own, and
  // refuses a companion or buffer with kBlobPanelForm. The model keeps pointers into both, which must outlive it. On
  // failure the model is not initialized; stream states are never touched.
  Status Init(const WeightBlob& blob, const model::WeightPanels& panels = model::WeightPanels()) {
    initialized_ = false;
    if (CheckBuildFingerprint() != Status::kOk) return Status::kBuildConfigMismatch;
    if (!blob.loaded()) return Status::kInvalidArgument;
    if (model::CheckPanelSource(blob, panels) != Status::kOk) return Status::kBlobPanelForm;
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

  // Profiling only, never on in production (off by default): every token
  // of a streaming step joins every mode's target set whatever its distance
  // to the previous endpoint. That is the work of the worst geometry (every
  // token within 30 m of every endpoint), reached whatever the scene, for
  // instruction counts and timing bounds; the outputs are not the model's.
  void SetProfileFullTargetSets(bool on) { full_target_sets_ = on; }
  bool profile_full_target_sets() const { return full_target_sets_; }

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

  // One step of `stream`; `trace` (optional) receives every block's output
  // (step_trace.h; null costs nothing).
  Status Step(int stream, const Input& in, Output* out, Trace* trace = nullptr) {
    const Status valid = CheckRequest(StepRequest{stream, &in, out, Status::kOk});
    if (valid != Status::kOk) return valid;
    return RunRow(stream, in, out, nullptr, trace);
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
      r.status = CheckRequest(r);
      if (r.status == Status::kOk) ++runnable;
    }
    if (runner_ == nullptr || runner_->workers() < 2 || runnable < 2) {
      for (int i = 0; i < n; ++i) {
        StepRequest& r = requests[i];
        if (r.status == Status::kOk) r.status = RunRow(r.stream, *r.input, r.output, nullptr);
      }
    } else {
      RunAcrossWorkers(requests, n);
    }
    for (int i = 0; i < n; ++i) {
      if (requests[i].status != Status::kOk) return requests[i].status;
    }
    return Status::kOk;
  }

  // Row API: for models that run SharpModel rows themselves and add their
  // own blocks (MultiAgentModel). A caller checks a row with CheckRow, then
  // runs it with RunRow (blocks split over the task runner) or RunRowOnWorker
  // (the whole row on one worker, inside that worker's task).

  // Step's checks of one row against `stream`'s memory (kStepBadStream for a
  // stream out of range; nothing is changed).
  Status CheckRow(int stream, const Input& in) const {
    if (stream < 0 || stream >= kStreams) return Status::kStepBadStream;
    return Validate(in, streams_[stream]);
  }
  // The forward pass of a checked row; mode_queries: the decoder's initial
  // queries (null: mode_embed). kStepNonFiniteOutput: out and memory untouched.
  Status RunRow(int stream, const Input& in, Output* out, const float* mode_queries, Trace* trace = nullptr) {
    return Run(in, streams_[stream], out, trace, 0, BlockExec(), mode_queries);
  }
  Status RunRowOnWorker(int worker, int stream, const Input& in, Output* out, const float* mode_queries) {
    model::Exec ex;
    ex.gemm = &gemm_[worker];
    return Run(in, streams_[stream], out, nullptr, worker, ex, mode_queries);
  }
  // A stream's memory, writable (the multi-agent memory overwrite); stream in range.
  State& row_state(int stream) { return streams_[stream]; }
  // One block's execution: the runner's workers (each with its GEMM scratch), or serial.
  model::Exec BlockExec() {
    model::Exec ex;
    if (runner_ != nullptr && runner_->workers() > 1) {
      ex.runner = runner_;
      ex.workers = runner_->workers();
    }
    ex.gemm = gemm_;
    return ex;
  }

 private:
  // Step's and StepMany's checks of one request, in order.
  Status CheckRequest(const StepRequest& r) const {
    if (!initialized_) return Status::kStepNotInitialized;
    if (r.stream < 0 || r.stream >= kStreams) return Status::kStepBadStream;
    if (r.input == nullptr || r.output == nullptr) return Status::kInvalidArgument;
    return Validate(*r.input, streams_[r.stream]);
  }

  // StepMany's runnable requests, in order, one per worker, 64 per parallel round.
  void RunAcrossWorkers(StepRequest* requests, int n) {
    struct Batch {
      SharpModel* self;
      StepRequest* requests;
      int order[64];
    };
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
            r.status = bt->self->RunRowOnWorker(worker, r.stream, *r.input, r.output, nullptr);
          },
          &b);
    }
  }

  static Status ValidateAgents(const Input& in) {
    for (int r = 0; r < in.num_agents; ++r) {
      if (!in.x_key_valid_mask[r]) continue;
      bool any = false;
      for (int t = 0; t < kT; ++t) any = any || in.x_valid_mask[r][t];
      if (!any) return Status::kStepAgentWithoutValidStep;
      if (in.x_type[r] < 0 || in.x_type[r] >= Cfg::kActorTypes) return Status::kStepBadAgentType;
      if (!model::AllFinite(&in.x_positions_diff[r][0][0], kT * 2) ||
          (Cfg::kHasSpeedFeature && !model::AllFinite(in.x_velocity_diff[r], kT)) ||
          !model::AllFinite(in.x_centers[r], 2) || !std::isfinite(in.x_angles[r][Cfg::kAngleSteps - 1])) {
        return Status::kStepNonFiniteInput;
      }
    }
    return Status::kOk;
  }

  static Status ValidateLanes(const Input& in) {
    bool any_lane = false;
    for (int r = 0; r < in.num_lanes; ++r) {
      if (!in.lane_key_valid_mask[r]) continue;
      any_lane = true;
      if (!model::AllFinite(&in.lane_positions[r][0][0], kP * 2) || !model::AllFinite(in.lane_centers[r], 2) ||
          !std::isfinite(in.lane_angles[r]) || !std::isfinite(in.lane_ids[r])) {
        return Status::kStepNonFiniteInput;
      }
    }
    return any_lane ? Status::kOk : Status::kStepNoValidLane;
  }

  // Step's input checks, in the order docs/robustness.md lists.
  static Status Validate(const Input& in, const State& state) {
    if (in.num_agents < 1 || in.num_agents > kA) return Status::kStepBadAgentCount;
    if (in.num_lanes < 1 || in.num_lanes > kL) return Status::kStepBadLaneCount;
    if (!in.x_key_valid_mask[0]) return Status::kStepFocalAgentInvalid;
    Status s = ValidateAgents(in);
    if (s == Status::kOk) s = ValidateLanes(in);
    if (s != Status::kOk) return s;
    if (!model::AllFinite(in.origin, 2) || !std::isfinite(in.theta) || !std::isfinite(in.timestamp)) {
      return Status::kStepNonFiniteInput;
    }
    if (state.has_previous) {
      const float dt = in.timestamp - state.timestamp;
      if (!(dt > 0.0f)) return Status::kStepTimestampNotIncreasing;
      // relay index int(dt / frame_rate) - 1 must be a step of the previous prediction.
      if (!(dt / Cfg::kFrameRate < static_cast<float>(kTf + 1))) return Status::kStepTimestampGapTooLarge;
    }
    return Status::kOk;
  }

  // The per-step buffers of one worker's step.
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-member-init): per-step working state, written before it is read
  struct Context {
    model::SceneTokens<Cfg> tokens;
    alignas(64) float x[size_t{kS}][size_t{kD}];
    alignas(64) float pos[size_t{kS}][size_t{kD}];
    model::TargetSets<Cfg> sets;
    float previous[size_t{kK}][size_t{2 * kTf}];
    float modes[size_t{kK}][size_t{kD}];
    float y_hat[size_t{kK}][size_t{2 * kTf}];
    float pi[size_t{kK}];
    float others[size_t{kA}][size_t{2 * kTf}];
    alignas(64) float arena[kArenaFloats];
  };

  // One model step as it passes from stage to stage.
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-member-init): per-step working state, written before it is read
  struct Pass {
    const Input& in;
    State& state;
    Output* out;
    Context& c;
    const model::Exec& ex;
    const float* mode_queries;  // the decoder's initial queries (null: mode_embed)
    bool has_prev;              // the stream has memory: target-centric encoder and relay run
    int relay_index = 0;
    float pose[4] = {0.0f, 0.0f, 0.0f, 0.0f};  // memory pose [dt, dtheta, dx, dy]
    Status status = Status::kOk;
    model::Scratch arena() const { return model::Scratch(c.arena, kArenaFloats); }
  };

  // Marks of one model step (a no-op without a hook).
  struct Marker {
    const TimingHook& hook;
    int stream;
    int worker;
    void operator()(TimedBlock b, bool end) const { detail::Mark(hook, b, end, -1, stream, worker); }
  };

  Status Run(const Input& in, State& state, Output* out, Trace* trace, int worker, const model::Exec& ex,
             const float* mode_queries) {
    const Marker mark{hook_, static_cast<int>(&state - streams_), worker};
    Pass p{in, state, out, ctx_[worker], ex, mode_queries, state.has_previous};
    mark(TimedBlock::kModelStep, false);
    if (trace != nullptr) BeginTrace(in, trace);
    Forward(p, trace, mark);
    mark(TimedBlock::kModelStep, true);
    return p.status;
  }

  // The forward pass: one stage per paper block, in order. Stage() applies
  // the timing marks and the trace around each; the blocks know of neither.
  void Forward(Pass& p, Trace* trace, const Marker& mark) {
    using M = SharpModel;
    Stage(TimedBlock::kEncoders, true, &M::Encoders, &M::RecordEncoders, p, trace, mark);
    Stage(TimedBlock::kTargetCentricEncoder, p.has_prev, &M::TargetCentric, &M::RecordTargetCentric, p, trace, mark);
    Stage(TimedBlock::kContextStreamer, true, &M::ContextStream, &M::RecordStreamed, p, trace, mark);
    Stage(TimedBlock::kSceneEncoder, true, &M::SceneEncode, &M::RecordSceneEncoded, p, trace, mark);
    Stage(TimedBlock::kMultimodalDecoder, true, &M::Decode, &M::RecordDecoder, p, trace, mark);
    Stage(TimedBlock::kAuxiliaryPredictor, true, &M::Auxiliary, nullptr, p, trace, mark);
    Stage(TimedBlock::kTrajectoryRelay, p.has_prev, &M::Relay, &M::RecordRelayed, p, trace, mark);
    Stage(TimedBlock::kOutputs, true, &M::Outputs, nullptr, p, trace, mark);
  }

  // Runs `run` between its block's marks when active, then (with a trace)
  // `record`, which also runs for an inactive stage (it knows what to keep).
  template <class Record>
  void Stage(TimedBlock block, bool active, void (SharpModel::*run)(Pass&), Record record, Pass& p, Trace* trace,
             const Marker& mark) {
    if (active) {
      mark(block, false);
      (this->*run)(p);
      mark(block, true);
    }
    if constexpr (!std::is_same_v<Record, std::nullptr_t>) {
      if (trace != nullptr) record(p, trace);
    }
  }

  // Agent encoder, lane encoder and positional embedding as one set of tasks
  // (agent chunks, the positional embedding, lane chunks), after the lane
  // encoder's folded weights (arena start; the tasks' scratch follows), then
  // the type embeddings. The encoders write into x, the type embeddings
  // make the tokens from it (so the trace sees both).
  void Encoders(Pass& p) {
    using AgentEnc = model::AgentEncoder<Cfg>;
    using LaneEnc = model::LaneEncoder<Cfg>;
    model::SceneTokens<Cfg>& tok = p.c.tokens;
    Tokenize(p.in, tok);
    const int na = tok.num_agents, nl = tok.num_lanes, n = na + nl;
    const int agent_chunks = AgentEnc::Chunks(na);
    float* fold = p.c.arena;
    float* tasks = p.c.arena + LaneEnc::kFoldFloats;
    float* encoded = &p.c.x[0][0];
    if (nl > 0) LaneEnc::Fold(w_.lane_embed, fold, tasks, p.ex.gemm);
    auto task = [&](int t, int wk) {
      model::Scratch s(tasks + static_cast<size_t>(wk) * kEncoderTaskFloats, kEncoderTaskFloats);
      const model::Exec serial = p.ex.Serial(wk);
      if (t < agent_chunks) {
        AgentEnc::Chunk(w_, p.in, tok.row, na, t, encoded, s, serial);
      } else if (t == agent_chunks) {
        model::PositionalEmbedding<Cfg>::Forward(w_.pos_embed, tok.center, tok.angle, n, &p.c.pos[0][0], s,
                                                 serial.gemm);
      } else {
        LaneEnc::Chunk(w_, p.in, tok.row + na, nl, t - agent_chunks - 1, fold, encoded + na * kD, s, serial);
      }
    };
    p.ex.For(agent_chunks + 1 + LaneEnc::Chunks(nl), task);
    for (int i = 0; i < na; ++i) model::AddActorTypeEmbedding(w_, kD, p.in.x_type[tok.row[i]], p.c.x[i], tok.embed[i]);
    for (int i = na; i < n; ++i) model::AddLaneTypeEmbedding(w_, kD, p.c.x[i], tok.embed[i]);
  }

  // The compact token axis: valid agents (focal first), then valid lanes.
  static void Tokenize(const Input& in, model::SceneTokens<Cfg>& tok) {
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
  }

  // Memory read (previous predictions in this frame, memory pose), then the
  // target-centric sets around the previous endpoints.
  void TargetCentric(Pass& p) {
    const State& st = p.state;
    p.relay_index = model::RelayIndex(p.in.timestamp, st.timestamp, Cfg::kFrameRate);
    model::ReprojectPrevious(&st.glo_y_hat[0][0][0], kK, kTf, p.relay_index, p.in.theta, &p.c.previous[0][0]);
    model::MemoryPose(p.in.timestamp, p.in.theta, p.in.origin, st.timestamp, st.theta, st.origin, p.pose);
    model::TargetCentricEncoder<Cfg>::Forward(w_, p.c.tokens, &p.c.previous[0][0], &p.c.sets, p.arena(), p.ex,
                                              full_target_sets_);
  }

  // x = tokens + pos_embed, then the instance-aware context streamer over the memory.
  void ContextStream(Pass& p) {
    const model::SceneTokens<Cfg>& tok = p.c.tokens;
    const int n = tok.count();
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < kD; ++j) p.c.x[i][j] = tok.embed[i][j] + p.c.pos[i][j];
    }
    model::StreamerMemory memory;
    if (p.has_prev) {
      memory.tokens = &p.state.x_encoder[0][0];
      memory.ids = p.state.ids;
      memory.count = p.state.num_tokens;
      memory.num_agents = p.state.num_agents;
    }
    model::ContextStreamer<Cfg>::Forward(w_, &p.c.x[0][0], tok.id, tok.num_agents, tok.num_lanes, memory, p.pose,
                                         p.arena(), p.ex);
  }

  void SceneEncode(Pass& p) {
    model::SceneEncoder<Cfg>::Forward(w_, &p.c.x[0][0], p.c.tokens.count(), p.arena(), p.ex);
  }

  void Decode(Pass& p) {
    Context& c = p.c;
    model::MultimodalDecoder<Cfg>::Forward(w_, &c.x[0][0], c.tokens.count(), p.has_prev ? &c.sets : nullptr,
                                           &c.modes[0][0], &c.y_hat[0][0], c.pi, p.arena(), p.ex, p.mode_queries);
  }

  // y_hat_others of the other agents (rows 1.. of the compact axis).
  void Auxiliary(Pass& p) {
    const int na = p.c.tokens.num_agents;
    if (na > 1) model::AuxiliaryPredictor<Cfg>::Forward(w_, &p.c.x[1][0], na - 1, &p.c.others[0][0], p.arena(), p.ex.gemm);
  }

  void Relay(Pass& p) {
    model::TrajectoryRelay<Cfg>::Forward(w_, &p.c.modes[0][0], &p.c.y_hat[0][0], &p.state.x_mode[0][0],
                                         &p.c.previous[0][0], p.pose, p.arena(), p.ex);
  }

  // The finite-output check before anything is written (an overflow must
  // neither reach the caller as kOk nor poison the stream's memory), then
  // the outputs and the memory write. The previous predictions are no longer
  // needed: their buffer takes the world-oriented memory trajectories.
  void Outputs(Pass& p) {
    Context& c = p.c;
    const int n = c.tokens.count(), na = c.tokens.num_agents;
    model::WorldOriented(&c.y_hat[0][0], kK * kTf, p.in.theta, &c.previous[0][0]);
    if (!model::AllFinite(&c.y_hat[0][0], kK * 2 * kTf) || !model::AllFinite(c.pi, kK) ||
        !model::AllFinite(&c.modes[0][0], kK * kD) || !model::AllFinite(&c.previous[0][0], kK * 2 * kTf) ||
        !model::AllFinite(&c.x[0][0], n * kD) || !model::AllFinite(&c.others[0][0], (na - 1) * 2 * kTf)) {
      p.status = Status::kStepNonFiniteOutput;
      return;
    }
    WriteOutputs(p);
    WriteMemory(p);
  }

  static void WriteOutputs(Pass& p) {
    const Context& c = p.c;
    Output* out = p.out;
    std::memcpy(out->y_hat, c.y_hat, sizeof out->y_hat);
    std::memcpy(out->pi, c.pi, sizeof out->pi);
    model::ModeProbabilities(c.pi, kK, out->probability);
    std::memset(out->y_hat_others, 0, sizeof out->y_hat_others);
    for (int i = 1; i < c.tokens.num_agents; ++i) {
      std::memcpy(out->y_hat_others[c.tokens.row[i] - 1], c.others[i - 1], sizeof(float) * 2 * kTf);
    }
    out->num_others = p.in.num_agents - 1;
  }

  static void WriteMemory(Pass& p) {
    const Context& c = p.c;
    State& state = p.state;
    const int n = c.tokens.count();
    state.has_previous = true;
    state.num_tokens = n;
    state.num_agents = c.tokens.num_agents;
    state.origin[0] = p.in.origin[0];
    state.origin[1] = p.in.origin[1];
    state.theta = p.in.theta;
    state.timestamp = p.in.timestamp;
    std::memcpy(state.ids, c.tokens.id, sizeof(float) * static_cast<size_t>(n));
    std::memcpy(state.source_index, c.tokens.source, sizeof(int16_t) * static_cast<size_t>(n));
    std::memcpy(state.x_mode, c.modes, sizeof state.x_mode);
    std::memcpy(state.glo_y_hat, c.previous, sizeof state.glo_y_hat);
    std::memcpy(state.x_encoder, c.x, sizeof(float) * static_cast<size_t>(n) * kD);
    // Bytes past the stored tokens are zero, so equal memories compare equal.
    if (n < kS) {
      std::memset(state.ids + n, 0, sizeof(float) * static_cast<size_t>(kS - n));
      std::memset(state.source_index + n, 0, sizeof(int16_t) * static_cast<size_t>(kS - n));
      std::memset(&state.x_encoder[n][0], 0, sizeof(float) * static_cast<size_t>(kS - n) * kD);
    }
  }

  // Trace records, one per stage: rows on the official token axis.
  static void BeginTrace(const Input& in, Trace* trace) {
    std::memset(static_cast<void*>(trace), 0, sizeof(Trace));
    trace->num_agents = in.num_agents;
    trace->num_lanes = in.num_lanes;
    for (int r = 0; r < in.num_agents; ++r) trace->token_valid[r] = in.x_key_valid_mask[r];
    for (int r = 0; r < in.num_lanes; ++r) trace->token_valid[in.num_agents + r] = in.lane_key_valid_mask[r];
  }

  static void RecordEncoders(const Pass& p, Trace* trace) {
    const model::SceneTokens<Cfg>& tok = p.c.tokens;
    for (int i = 0; i < tok.count(); ++i) {
      float* dst = i < tok.num_agents ? trace->agent_encoder[tok.row[i]] : trace->lane_encoder[tok.row[i]];
      std::memcpy(dst, p.c.x[i], sizeof(float) * kD);
    }
    ScatterTokens(tok, &tok.embed[0][0], &trace->tokens[0][0]);
    ScatterTokens(tok, &p.c.pos[0][0], &trace->pos_embed[0][0]);
  }

  static void RecordTargetCentric(const Pass& p, Trace* trace) {
    if (!p.has_prev) return;
    const model::TargetSets<Cfg>& sets = p.c.sets;
    trace->has_previous = true;
    trace->relay_index = p.relay_index;
    std::memcpy(trace->memory_pose, p.pose, sizeof p.pose);
    std::memcpy(trace->previous_y_hat, p.c.previous, sizeof p.c.previous);
    for (int k = 0; k < kK; ++k) {
      trace->target_count[k] = sets.count[k];
      for (int j = 0; j < sets.count[k]; ++j) trace->target_members[k][j] = p.c.tokens.source[sets.member[k][j]];
      std::memcpy(trace->target_sets[k], sets.feat[k], sizeof(float) * static_cast<size_t>(sets.count[k]) * kD);
    }
  }

  static void RecordStreamed(const Pass& p, Trace* trace) {
    ScatterTokens(p.c.tokens, &p.c.x[0][0], &trace->streamed[0][0]);
  }

  static void RecordSceneEncoded(const Pass& p, Trace* trace) {
    ScatterTokens(p.c.tokens, &p.c.x[0][0], &trace->scene_encoded[0][0]);
  }

  static void RecordDecoder(const Pass& p, Trace* trace) {
    std::memcpy(trace->decoder_modes, p.c.modes, sizeof p.c.modes);
    std::memcpy(trace->y_hat_decoder, p.c.y_hat, sizeof p.c.y_hat);
    std::memcpy(trace->pi_decoder, p.c.pi, sizeof p.c.pi);
  }

  static void RecordRelayed(const Pass& p, Trace* trace) {
    std::memcpy(trace->modes_relayed, p.c.modes, sizeof p.c.modes);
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
  bool full_target_sets_ = false;  // SetProfileFullTargetSets
  TaskRunner* runner_ = nullptr;
  TimingHook hook_{};
  size_t packed_used_ = 0;
  State streams_[size_t{kStreams}];
  Context ctx_[size_t{kMaxWorkers}];
  ops::GemmScratch gemm_[size_t{kMaxWorkers}];
};

}  // namespace sharp
