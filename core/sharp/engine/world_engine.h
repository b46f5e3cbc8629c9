// WorldEngine: the deterministic world-frame step API of sharp-embedded.
//
//   static WorldEngine<Cfg> engine;           // one object of compile-time size (megabytes):
//                                             // the model, Cfg::kMaxStreams stream slots (+1
//                                             // spare stream per batch row), all scratch
//   static WorldEngine<Cfg>::SceneInput scene;  // filled by the integrator every step (.bss)
//                                             // (scene::SceneInput for AV2; preset_scene.h)
//   static WorldStepResult<Cfg, 16> result;   // written by Step: 16 target rows here (default
//                                             // scene::kMaxTargets = 64: 6.8 MB); 111 kB per
//                                             // row with 64 agents, 101 kB of it the others'
//                                             // trajectories (docs/integration.md)
//   Status s = engine.Init(blob, panels);     // once; panels: where the packed weights are
//                                             // (model::WeightPanels); options: WorldEngineOptions
//   engine.SetTaskRunner(&runner);            // optional: targets and blocks on worker threads
//   engine.SetTimingHook(hook);               // optional: per-block marks (sharp/timing_hook.h)
//   s = engine.Step(scene, &result);          // every observation window (e.g. 1 s)
//
// One Step prepares the scene once (scene/preprocess.h: PrepareScene), then for
// every requested target in SceneInput::target_ids order: preprocesses it
// (PreprocessTarget), runs its stream through the model (SharpModel::Step) and
// converts the outputs to the world frame (world_frame.h: double precision
// from the float32 model outputs). Per target the result holds the status, the
// K = 6 trajectories of T_f = 100 points and their probabilities, the truncated
// flag, and the other agents' single-trajectory predictions (y_hat_others) with
// their track ids, all in the world frame. Trajectory point i is the position
// (i + 1) frames (0.1 s each) after the window's last (current) frame; with the
// AV2 clock (time_s = step * 0.1 for the window ending at frame step - 1) that
// is time time_s + 0.1 * i.
// Presets (preset_scene.h): the scene input, the preprocessing and the sizes
// follow Cfg's dataset; AV1 is K = 6 x 45 frames of 0.1 s from 5-frame
// windows, nuScenes K = 5 x 16 frames of 0.5 s from 2-frame windows, each with
// its QuirkMode (scene/quirk_mode.h, docs/presets_data.md).
//
// Streams, one per target, in slots keyed by track id (the table is
// sharp/engine/stream_slots.h, shared with the multi-agent engine):
//   * a track id without a slot gets a fresh stream (the model's "no previous
//     step" state: its first prediction uses the current scene as memory);
//   * a slot's memory is used while it is at most `slot_retention_s` old
//     (default 3 s): age = time_s - time of the slot's last SUCCESSFUL step. At
//     the start of every accepted step each slot older than that is freed (its
//     stream reset), whether or not its track is a target of this step; a
//     target absent for up to 3 s therefore continues its stream, one absent
//     for longer starts afresh. A target-level error does not refresh the age.
//   * slots full (a new track id, no free slot): the new target takes the slot
//     of the least recently stepped track that is NOT a target of this step
//     (ties: the lowest slot index), which is then forgotten
//     (WorldTargetResult::evicted). Slots of this step's targets are never
//     taken, even when that target fails this step; if every slot belongs to a
//     target of this step, the new target is not predicted and gets
//     kEngineSlotsFull. Why: every target that is present now should get a
//     prediction (a track with no prediction at all is the worst output for a
//     planner), while a present target must never lose its history to a
//     newcomer, and an absent track's memory is the least valuable one (if it
//     returns it restarts cleanly, as the model does at a first step). The
//     policy is deterministic: it depends only on the sequence of inputs.
//   * the eviction is atomic: a new target is first run on the spare stream
//     and only on success does it take the slot (the spare and the slot swap
//     streams), so a failing new target evicts nothing.
//
// Errors (sharp/status.h). Step-level: the step is rejected, result->status
// says why, result->num_targets is 0, and the engine (streams, slots, clock)
// is left bit for bit as it was. Checked in this order:
//   kInvalidArgument (result null), kStepNotInitialized (no successful Init),
//   PrepareScene's: kSceneTooManyTracks / kSceneTooManyLanes /
//   kSceneTooManyTargets (a count outside 0..capacity), kSceneNonFinite (NaN,
//   Inf or beyond float32 in time_s), kSceneTimeOutOfRange (|time_s| >
//   scene::kMaxTimeS), kSceneBadObjectType, kSceneDuplicateTrackId,
//   kSceneNonFinite (a lane point), kSceneLaneOutOfRange (a lane point beyond
//   scene::kMaxWorldCoordinateM), kSceneDegenerateLane (centerline points 9
//   and 10 coincide in float32), kSceneNoLanes (num_lanes == 0); then
//   kEngineResultTooSmall (more targets than the result has rows);
//   kEngineDuplicateTargetId; then the clock (step_clock.h):
//   kStepTimestampNotIncreasing (time_s not strictly after the previous
//   accepted step's, in double or in the float32 timestamp the model sees),
//   kEngineClockJump (more than options.max_time_jump_s, default 60 s, after
//   it). A refused glitch changes nothing, so the next step on the true clock
//   continues; after a real discontinuity call Reset() and step again.
// Bad tracks are contained, not step errors: a track with NaN/Inf, a value
// beyond float32 or beyond a plausibility limit (scene_input.h: coordinates,
// speed, frame-to-frame displacement) in any valid frame is dropped from the
// step: it is no agent of any target, WorldStepResult::dropped_track_ids
// names it, the other targets are predicted as if it were absent. Why: one
// corrupt track (a far-away non-target) must not silence the whole scene.
// Target-level (in that target's row; the other targets run; the target's
// stream and slot are untouched, a new target takes no slot):
//   kSceneTargetNotFound (no track with that id), kSceneBadTrack (the target's
//   own track was dropped), kSceneTargetNotObserved (not valid in the
//   window's last frame), kSceneHeadingOutOfRange, kSceneNoLanes (no lane
//   point inside the target's 150 m box), kEngineSlotsFull, and any kStep*
//   code of SharpModel::Step (e.g. kStepNonFiniteInput when values overflow in
//   the focal frame, kStepTimestampGapTooLarge, kStepNonFiniteOutput when the
//   network overflowed: its memory is not written, the stream continues from
//   its last finite memory).
// A row with an error holds NaN trajectories and probabilities and no others;
// a kOk row is finite in every field (the model checks its outputs).
//
// Timestamps: the model sees float32(time_s) (scene_input.h) and the official
// model derives the relay index from float32 differences, so keep the stream
// clock small (seconds since the engine started, or since an epoch the
// integrator resets): at 36,000 s float32 resolves 4 ms; beyond
// scene::kMaxTimeS = 131,072 s steps are refused.
//
// No heap, no exceptions, no locks, bounded work (the capacities); not
// thread-safe per object. Deterministic: the same sequence of inputs gives
// bit-identical results and state, on every run and in every engine object.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "sharp/blob/blob_loader.h"
#include "sharp/engine/preset_scene.h"
#include "sharp/engine/step_clock.h"
#include "sharp/engine/stream_slots.h"
#include "sharp/engine/world_frame.h"
#include "sharp/model/model_io.h"
#include "sharp/model/sharp_model.h"
#include "sharp/model/stream_state.h"
#include "sharp/scene/preprocess.h"
#include "sharp/scene/scene_input.h"
#include "sharp/parallel.h"
#include "sharp/status.h"
#include "sharp/timing_hook.h"

namespace sharp::engine {

struct WorldEngineOptions {
  // Largest age (seconds) of a slot's memory that is still used; older slots
  // are freed. Range [0, T_f * frame = 10 s (AV2), 4.5 s (AV1), 8 s
  // (nuScenes)]: the model cannot relay a
  // prediction older than its horizon (kStepTimestampGapTooLarge).
  double slot_retention_s = 3.0;
  // Largest time_s step from the previous accepted step; a larger one is a
  // clock fault (kEngineClockJump, step_clock.h). Range (0, 2 * kMaxTimeS].
  double max_time_jump_s = kDefaultMaxTimeJumpS;
};

// The result of one target.
template <class Cfg>
struct WorldTargetResult {
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr int kOthers = Cfg::kMaxAgents - 1;

  int64_t track_id;  // SceneInput::target_ids[i]
  Status status;     // kOk: the fields below are valid
  int32_t slot;      // its slot after the step; -1 if it has none
  bool new_stream;   // this prediction was its stream's first (no memory used)
  bool evicted;      // it took the slot of evicted_track_id (see the policy above)
  int64_t evicted_track_id;
  bool truncated;    // more agents or lanes passed the official rules than the model holds
                     // (the nearest were kept; preprocess.h)
  // The focal frame the model used (float32 values widened).
  double origin[2];
  double theta;
  // World frame, metres: trajectories[k][i] is mode k's position (i + 1) frames
  // after the current frame.
  double trajectories[kK][kTf][2];
  float probabilities[kK];  // softmax of the model's logits (float32)
  // The other agents the model saw, in token order (SceneInput track order),
  // one trajectory each (the auxiliary predictor's y_hat_others, which the
  // official model outputs relative to each agent's own current position;
  // here absolute), world frame.
  int32_t num_others;
  int64_t other_track_ids[kOthers];
  double others[kOthers][kTf][2];
};

// MaxRows: targets per step the result holds (a step with more targets is
// rejected with kEngineResultTooSmall); size it to the integrator's target list.
template <class Cfg, int MaxRows = scene::kMaxTargets>
struct WorldStepResult {
  static constexpr int kMaxRows = MaxRows;
  static_assert(MaxRows >= 1 && MaxRows <= scene::kMaxTargets, "1 .. scene::kMaxTargets rows");

  Status status;        // step-level status (kOk: the rows below are filled)
  double time_s;        // SceneInput::time_s of the step
  int32_t num_targets;  // rows in use (= SceneInput::num_targets when accepted, else 0)
  // Tracks dropped from this step for a non-finite or implausible value
  // (scene_input.h), in input order; set whenever PrepareScene accepted the
  // scene (also when a later step-level check refused the step), else 0.
  int32_t num_dropped;
  int64_t dropped_track_ids[scene::kMaxTracks];
  WorldTargetResult<Cfg> targets[MaxRows];  // row i: target_ids[i]
};

namespace detail {
// The model configuration of a WorldEngine<Cfg>: Cfg with one spare stream
// per target of a batch (the model's kMaxWorkers).
template <class Cfg>
struct WithSpareStream : Cfg {
  static constexpr int kMaxStreams = Cfg::kMaxStreams + ::sharp::detail::MaxWorkersOf<Cfg>::value;
};
}  // namespace detail

template <class Cfg>
class WorldEngine {
 public:
  using ModelCfg = detail::WithSpareStream<Cfg>;
  using Model = SharpModel<ModelCfg>;
  using State = StreamState<ModelCfg>;
  using Result = WorldStepResult<Cfg>;  // the default (64 rows); Step takes any row count
  using TargetResult = WorldTargetResult<Cfg>;

  static constexpr int kSlots = Cfg::kMaxStreams;
  // Targets whose model steps run together (SharpModel::StepMany): one per
  // worker of the largest TaskRunner (Cfg::kMaxWorkers, default 2).
  static constexpr int kBatch = Model::kMaxWorkers;
  static constexpr int kModelStreams = kSlots + kBatch;  // the slots' streams and one spare per batch row
  static constexpr size_t kPackedWeightFloats = Model::kPackedWeightFloats;  // a WeightPanels buffer
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;
  // The world-frame scene of Cfg's dataset (preset_scene.h): scene::SceneInput
  // for AV2, scene::av1::SceneInput, scene::nuscenes::SceneInput.
  using Scene = PresetScene<Cfg>;
  using SceneInput = typename Scene::Input;
  static constexpr double kMaxRetentionS = Cfg::kFutureSteps * Scene::kFrameS;

  WorldEngine() { Reset(); }
  WorldEngine(const WorldEngine&) = delete;
  WorldEngine& operator=(const WorldEngine&) = delete;

  // Resolves the weights (SharpModel::Init statuses) and validates the options
  // (kEngineBadOptions). Forgets every stream, slot and the clock, also on
  // failure (memory computed with other weights is meaningless).
  Status Init(const WeightBlob& blob, const WorldEngineOptions& options = WorldEngineOptions()) {
    return Init(blob, model::WeightPanels(), options);
  }
  // As above, with the packed weight panels from `panels` (model::WeightPanels:
  // a companion file made by codegen/sharp-pack, so Init copies nothing, or an
  // integrator buffer of kPackedWeightFloats floats Init packs into).
  Status Init(const WeightBlob& blob, const model::WeightPanels& panels, const WorldEngineOptions& options = WorldEngineOptions()) {
    Reset();
    initialized_ = false;
    if (!(options.slot_retention_s >= 0.0 && options.slot_retention_s <= kMaxRetentionS)) {
      return Status::kEngineBadOptions;
    }
    if (!(options.max_time_jump_s > 0.0 && options.max_time_jump_s <= 2.0 * scene::kMaxTimeS)) {
      return Status::kEngineBadOptions;
    }
    const Status s = model_.Init(blob, panels);
    if (s != Status::kOk) return s;
    options_ = options;
    initialized_ = true;
    return Status::kOk;
  }

  bool initialized() const { return initialized_; }
  const WorldEngineOptions& options() const { return options_; }

  // Threads: `runner` (1..kBatch workers, outliving its use) runs the model
  // steps of up to kBatch targets at once, one per worker, and a batch of one
  // target (or a step with one target) block by block on all workers. Results,
  // streams and slots are bit-identical for every runner and worker count
  // (the slot decisions are made in target order after each batch, exactly as
  // one target after another would make them). kInvalidArgument (no change)
  // for more than kBatch workers. Null: serial (the default).
  Status SetTaskRunner(TaskRunner* runner) { return model_.SetTaskRunner(runner); }
  TaskRunner* task_runner() const { return model_.task_runner(); }

  // Per-block timing marks (sharp/timing_hook.h) of every step: kWorldStep,
  // kPrepareScene, per target kPreprocessTarget and kWorldFrame (row = the
  // target's result row), per batch kTargetBatch, and inside it the model's
  // blocks (stream, worker). mark null: off (the default).
  void SetTimingHook(const TimingHook& hook) {
    hook_ = hook;
    model_.SetTimingHook(hook);
  }

  // Forgets every stream, every slot and the previous step's time; the
  // weights and options stay. The documented recovery after a real clock
  // discontinuity (kEngineClockJump on every step, step_clock.h) and after
  // any other break of the observation sequence: the next step starts afresh.
  void Reset() {
    for (int i = 0; i < kModelStreams; ++i) model_.ResetStream(i);
    slots_.Reset();
    clock_.Reset();
  }

  // One step (see the top of this file).
  template <int MaxRows>
  Status Step(const SceneInput& scene, WorldStepResult<Cfg, MaxRows>* result) {
    detail_mark(TimedBlock::kWorldStep, false, -1);
    const Status s = StepRows(scene, result);
    detail_mark(TimedBlock::kWorldStep, true, -1);
    return s;
  }

  // Introspection (tests, tools).
  const WorldSlot& slot(int i) const { return slots_.slot(i); }
  int FindSlot(int64_t track_id) const { return slots_.Find(track_id); }
  const State* slot_state(int i) const {
    return i >= 0 && i < kSlots ? model_.stream_state(slots_.slot(i).stream) : nullptr;
  }
  int spare_stream(int j = 0) const { return slots_.spare(j); }
  const Model& model() const { return model_; }
  bool has_previous_step() const { return clock_.has_previous(); }
  double previous_time_s() const { return clock_.previous_s(); }

 private:
  void detail_mark(TimedBlock b, bool end, int row) const { ::sharp::detail::Mark(hook_, b, end, row, -1, 0); }

  template <int MaxRows>
  Status StepRows(const SceneInput& scene, WorldStepResult<Cfg, MaxRows>* result) {
    if (result == nullptr) return Status::kInvalidArgument;
    bool prepared = false;
    const Status accepted = Accept(scene, MaxRows, &prepared);
    result->time_s = scene.time_s;
    result->num_dropped = prepared ? prepared_.num_dropped : 0;
    for (int i = 0; i < result->num_dropped; ++i) result->dropped_track_ids[i] = prepared_.dropped_track_id[i];
    if (accepted != Status::kOk) {
      result->status = accepted;
      result->num_targets = 0;
      return accepted;
    }
    result->status = Status::kOk;
    result->num_targets = scene.num_targets;

    // The step is accepted: advance the clock, free stale slots, protect the
    // slots of this step's targets.
    clock_.Advance(scene.time_s, prepared_.timestamp);
    slots_.FreeStale(scene.time_s, options_.slot_retention_s, ResetFn{&model_});
    for (int t = 0; t < scene.num_targets; ++t) {
      const int slot = FindSlot(scene.target_ids[t]);
      if (slot >= 0) slots_.Protect(slot);
    }
    // Targets in batches of kBatch, in target order: preprocess each (serial),
    // run the batch's model steps together (StepMany: one target per worker),
    // then decide slots and fill rows in target order. The slot table is
    // only read and changed in that last, serial phase, in the order one
    // target after another would use, so the batching changes no decision:
    // Choose() depends on the free and unprotected slots only, and every
    // slot a batch's targets step on is protected.
    for (int t = 0; t < scene.num_targets;) {
      int nb = 0, spares = 0;
      for (; t < scene.num_targets && nb < kBatch; ++t) {
        const int stream = BeginTarget(scene.target_ids[t], t, nb, spares, &result->targets[t]);
        if (stream < 0) continue;
        requests_[nb] = typename Model::StepRequest{stream, &inputs_[nb], &outputs_[nb], Status::kOk};
        rows_[nb++] = t;
      }
      detail_mark(TimedBlock::kTargetBatch, false, -1);
      model_.StepMany(requests_, nb);
      detail_mark(TimedBlock::kTargetBatch, true, -1);
      spares = 0;
      for (int b = 0; b < nb; ++b) CommitTarget(b, rows_[b], scene.time_s, &spares, &result->targets[rows_[b]]);
    }
    return Status::kOk;
  }

  // Step-level validation; on kOk prepared_ holds the scene. *prepared: PrepareScene accepted it.
  Status Accept(const SceneInput& scene, int max_rows, bool* prepared) {
    if (!initialized_) return Status::kStepNotInitialized;
    detail_mark(TimedBlock::kPrepareScene, false, -1);
    const Status s = Scene::Prepare(scene, prepared_);
    detail_mark(TimedBlock::kPrepareScene, true, -1);
    if (s != Status::kOk) return s;
    *prepared = true;
    if (scene.num_targets > max_rows) return Status::kEngineResultTooSmall;
    for (int i = 0; i < scene.num_targets; ++i) {
      for (int j = i + 1; j < scene.num_targets; ++j) {
        if (scene.target_ids[i] == scene.target_ids[j]) return Status::kEngineDuplicateTargetId;
      }
    }
    return clock_.Check(scene.time_s, prepared_.timestamp, options_.max_time_jump_s);
  }

  struct ResetFn {
    Model* model;
    void operator()(int stream) const { model->ResetStream(stream); }
  };

  static void Poison(TargetResult* r) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    r->origin[0] = r->origin[1] = r->theta = nan;
    for (int k = 0; k < kK; ++k) {
      r->probabilities[k] = std::numeric_limits<float>::quiet_NaN();
      for (int i = 0; i < kTf; ++i) r->trajectories[k][i][0] = r->trajectories[k][i][1] = nan;
    }
    r->num_others = 0;
  }

  // A target's row before its model step; preprocesses it into batch row b.
  // Returns the stream to step (its slot's, or the next spare for a new
  // target), or -1 when the row is final already (an error).
  int BeginTarget(int64_t id, int row, int b, int& spares, TargetResult* r) {
    r->track_id = id;
    r->slot = FindSlot(id);
    r->new_stream = false;
    r->evicted = false;
    r->evicted_track_id = 0;
    r->truncated = false;
    Poison(r);
    detail_mark(TimedBlock::kPreprocessTarget, false, row);
    const Status s = Scene::Preprocess(prepared_, id, scratch_, inputs_[b], infos_[b]);
    detail_mark(TimedBlock::kPreprocessTarget, true, row);
    if (s != Status::kOk) {
      r->status = s;
      return -1;
    }
    r->truncated = infos_[b].truncated;
    if (r->slot >= 0) return slots_.slot(r->slot).stream;
    // No slot can be had now: none later in this step either (slots only get
    // protected), so do not run it.
    if (slots_.Choose() < 0) {
      r->status = Status::kEngineSlotsFull;
      return -1;
    }
    return slots_.spare(spares++);  // spares are always reset: a fresh stream
  }

  // After the batch's model steps, in target order: the slot decision and the row.
  void CommitTarget(int b, int row, double time_s, int* spares, TargetResult* r) {
    const Status s = requests_[b].status;
    int slot = r->slot;
    if (slot >= 0) {
      if (s != Status::kOk) {
        r->status = s;
        return;
      }
      slots_.Touch(slot, time_s);
    } else {
      const int spare = (*spares)++;
      slot = slots_.Choose();
      if (slot < 0 || s != Status::kOk) {
        // Taken by an earlier target of this batch; the spare's step (if it
        // succeeded) is undone. A failed step left the spare untouched.
        if (s == Status::kOk) model_.ResetStream(slots_.spare(spare));
        r->status = slot < 0 ? Status::kEngineSlotsFull : s;
        return;
      }
      if (slots_.slot(slot).used) {
        r->evicted = true;
        r->evicted_track_id = slots_.slot(slot).track_id;
      }
      // Commit only on success: the spare and the slot swap streams.
      model_.ResetStream(slots_.Adopt(slot, r->track_id, time_s, spare));
      r->slot = slot;
      r->new_stream = true;
    }
    r->status = Status::kOk;
    detail_mark(TimedBlock::kWorldFrame, false, row);
    Fill(r, b);
    detail_mark(TimedBlock::kWorldFrame, true, row);
  }

  void Fill(TargetResult* r, int b) const {
    const ModelInput<ModelCfg>& input_ = inputs_[b];
    const ModelOutput<ModelCfg>& output_ = outputs_[b];
    r->origin[0] = static_cast<double>(input_.origin[0]);
    r->origin[1] = static_cast<double>(input_.origin[1]);
    r->theta = static_cast<double>(input_.theta);
    FocalToWorld(&output_.y_hat[0][0][0], kK * kTf, input_.origin, input_.theta, &r->trajectories[0][0][0]);
    std::memcpy(r->probabilities, output_.probability, sizeof r->probabilities);
    const int n = input_.num_agents - 1;
    r->num_others = n;
    for (int j = 0; j < n; ++j) {
      r->other_track_ids[j] = input_.agent_ids[1 + j];
      // Relative to that agent's own current position (world_frame.h).
      FocalToWorld(&output_.y_hat_others[j][0][0], kTf, input_.origin, input_.theta, &r->others[j][0][0],
                   input_.x_centers[1 + j]);
    }
  }

  Model model_;
  typename Scene::Prepared prepared_;
  typename Scene::Scratch scratch_;
  // One per batch row.
  ModelInput<ModelCfg> inputs_[kBatch];
  scene::PreprocessInfo<ModelCfg> infos_[kBatch];
  ModelOutput<ModelCfg> outputs_[kBatch];
  typename Model::StepRequest requests_[kBatch];
  int rows_[kBatch] = {};
  TimingHook hook_{};
  StreamSlots<kSlots, kBatch> slots_;
  StepClock clock_;
  bool initialized_ = false;
  WorldEngineOptions options_;
};

}  // namespace sharp::engine
