// MultiAgentWorldEngine: the world-frame step API of the multi-agent SHARP
// model (AV2 MA benchmark): K jointly consistent "worlds" for a list of agents.
//
//   using Cfg = sharp::Av2MaEngineConfig<64, 256, 8>;  // 8 rows; 8 stream slots
//   static MultiAgentWorldEngine<Cfg> engine;          // fixed size: static storage
//   static scene::SceneInput scene;                    // filled every step
//   static MultiAgentStepResult<Cfg> result;
//   Status s = engine.Init(blob);                      // an MA blob (multi_agent == 1)
//   scene.num_targets = 3;                             // the rows of this step:
//   scene.target_ids[0] = ego_relevant_id;             //   row 0 = the reference agent
//   scene.target_ids[1] = a; scene.target_ids[2] = b;  //   then the other agents
//   s = engine.Step(scene, &result);
//   result.worlds[k].probability, result.worlds[k].trajectories[r][i]  // world k, row r
//
// Rows: SceneInput::target_ids IN ORDER are the rows of the scene (the same
// list a single-agent integrator fills; here its order matters): row 0 is the
// reference agent (official: the focal agent; its decoder starts from
// mode_embed, the others' from new_mode_embed), rows 1.. the other agents
// (official: the scored agents, in lexicographic order of their track-id
// strings). 1..Cfg::kMaxRows rows.
//
// One Step: PrepareScene once, then per row PreprocessTarget in that row's
// own frame, then MultiAgentModel::Step over all rows (each row's single-agent
// forward with its own stream, the consistency module across the rows, the
// memory overwrite; sharp/model/multi_agent_model.h), then the conversion to
// the world frame (world_frame.h: double from the float32 outputs; the
// official submission converts the same way, ma_submission_av2.py).
// Result: per row its single-agent K modes and probabilities (world frame),
// and K worlds, each one trajectory per row (world frame) and one probability
// (softmax of the consistency module's logit, float32) for the whole world.
// Trajectory point i is (i + 1) frames after the window's last frame.
//
// Streams per agent, in slots keyed by track id: the single-agent engine's
// table and policy (stream_slots.h, world_engine.h): memory kept while at
// most slot_retention_s old (default 3 s), stale slots freed at the start of
// every accepted step, a new agent takes the lowest free slot or else the
// least recently stepped slot of an agent that is not a row of this step.
// Cfg::kMaxStreams >= kMaxRows, so a row always finds a slot.
//   * an agent JOINS the list (a new row): it gets a fresh stream, so its
//     first step uses the current scene as memory (the model's "no previous
//     step" state), while the other rows continue theirs. The consistency
//     module then mixes it with the others as usual.
//   * an agent LEAVES the list: its slot is kept for slot_retention_s (it is
//     simply not stepped); if it rejoins within that time it continues its
//     stream (relay over the gap), later it starts afresh. The consistency
//     module keeps no memory, so the others are not affected beyond this step.
//   * the list stays the same (same ids, same order, every step accepted): the
//     result equals the official MA model's streaming loop with one scene per
//     batch (its rows indexed by row, which then is the same as by agent).
//     Reordering rows is allowed: memory follows the agent, not the row.
// Deterministic: the same sequence of inputs gives the same bits, for every
// worker count (SetTaskRunner) and in every engine object.
//
// Errors (sharp/status.h). The official model needs every row valid (a row
// without a valid current state breaks its memory overwrite), so a bad row
// refuses the WHOLE step; no row is dropped silently. A bad CONTEXT track
// (non-finite or implausible in a valid frame, scene_input.h) is dropped as
// in WorldEngine and named in result->dropped_track_ids; a row whose own
// track is bad gets kSceneBadTrack (and refuses the step, as any bad row). Every refusal leaves
// the engine (streams, slots, spares, clock) bit for bit as it was; then
// result->status is the refusal, nothing is predicted (every trajectory and
// probability NaN) and result->bad_row names the failing row (-1 for a
// step-level refusal). Checked in this order:
//   kInvalidArgument (result null), kStepNotInitialized, PrepareScene's
//   statuses (world_engine.h lists them), kStepBadRowCount (num_targets
//   outside 1..kMaxRows), kEngineDuplicateTargetId, kStepTimestampNotIncreasing,
//   kEngineClockJump (step_clock.h: a glitch is refused and changes nothing;
//   after a real discontinuity Reset()); then every row's preprocessing, ALL
//   rows (each row's status in result->rows[r].status, bad_row = the first bad
//   one): kSceneTargetNotFound (unknown track id), kSceneBadTrack,
//   kSceneTargetNotObserved, kSceneHeadingOutOfRange, kSceneNoLanes; then the
//   model's checks of each row in order, stopping at the first bad row
//   (MultiAgentModel::Step: e.g. kStepNonFiniteInput,
//   kStepTimestampGapTooLarge). The one exception to "changes nothing":
//   kStepNonFiniteOutput (the network overflowed; bad_row = that row, or -1
//   for the consistency module): the model reset every row's stream, so those
//   rows' slots are freed (they start afresh next step); slots of other
//   agents, the spares and the clock stay as they were.
// Atomic: the step is planned on a copy of the slot table (stale slots freed,
// new rows on spare streams, which are always fresh: one spare per row) and
// the copy is committed only after the model accepted every row. The price is
// kMaxRows extra stream states (a StreamState is about 170 KiB at 64 agents /
// 256 lanes; the 8-row engine with 8 slots is about 36 MiB in all, mostly the
// packed weights and step scratch of the model).
//
// No heap, no exceptions, no locks; not thread-safe per object. Timestamps:
// as WorldEngine (keep the stream clock small: float32 timestamps).
#pragma once

#include <cstdint>
#include <cstring>
#include <limits>

#include "sharp/blob/blob_loader.h"
#include "sharp/engine/step_clock.h"
#include "sharp/engine/stream_slots.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine/world_frame.h"
#include "sharp/model/model_io.h"
#include "sharp/model/multi_agent_io.h"
#include "sharp/model/multi_agent_model.h"
#include "sharp/parallel.h"
#include "sharp/scene/preprocess.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"

namespace sharp::engine {

struct MultiAgentEngineOptions {
  // As WorldEngineOptions::slot_retention_s: [0, T_f * 0.1 s].
  double slot_retention_s = 3.0;
  // As WorldEngineOptions::max_time_jump_s: (0, 2 * kMaxTimeS] (step_clock.h).
  double max_time_jump_s = kDefaultMaxTimeJumpS;
};

// One row (agent) of a step.
template <class Cfg>
struct MultiAgentRowResult {
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;

  int64_t track_id;  // SceneInput::target_ids[r]
  Status status;     // this row's checks (kOk also when another row refused the step)
  int32_t slot;      // its slot after the step; -1 if none
  bool new_stream;   // its stream's first step (joined now, or memory expired)
  bool evicted;      // it took the slot of evicted_track_id
  int64_t evicted_track_id;
  bool truncated;    // more agents or lanes passed the official rules than a row holds
  double origin[2];  // the row's own frame (float32 values widened)
  double theta;
  // Its single-agent modes (the rows' SA outputs), world frame, metres.
  double trajectories[kK][kTf][2];
  float probabilities[kK];  // softmax of its SA logits (float32)
};

// One world: mode k of every row, refined jointly, and one probability.
template <class Cfg>
struct MultiAgentWorld {
  float probability;  // softmax over the K worlds of the consistency logits (float32)
  float logit;        // the consistency module's pi
  double trajectories[Cfg::kMaxRows][Cfg::kFutureSteps][2];  // row r, world frame, metres
};

template <class Cfg>
struct MultiAgentStepResult {
  static constexpr int kMaxRows = Cfg::kMaxRows;
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;

  Status status;     // kOk: everything below is valid
  double time_s;     // SceneInput::time_s
  int32_t num_rows;  // SceneInput::num_targets when past the step-level checks, else 0
  int32_t bad_row;   // the first refused row, -1 if none
  // Tracks dropped from this step (non-finite or implausible, scene_input.h),
  // in input order; set whenever PrepareScene accepted the scene, else 0.
  int32_t num_dropped;
  int64_t dropped_track_ids[scene::kMaxTracks];
  MultiAgentRowResult<Cfg> rows[kMaxRows];
  MultiAgentWorld<Cfg> worlds[kK];
};

namespace detail {
// The model configuration of an engine: one spare stream per row beside the slots.
template <class Cfg>
struct WithRowSpares : Cfg {
  static constexpr int kMaxStreams = Cfg::kMaxStreams + Cfg::kMaxRows;
};
}  // namespace detail

template <class Cfg>
class MultiAgentWorldEngine {
 public:
  using ModelCfg = detail::WithRowSpares<Cfg>;
  using Model = MultiAgentModel<ModelCfg>;
  using State = StreamState<ModelCfg>;
  using Result = MultiAgentStepResult<Cfg>;
  using RowResult = MultiAgentRowResult<Cfg>;
  using Slots = StreamSlots<Cfg::kMaxStreams, Cfg::kMaxRows>;

  static constexpr int kSlots = Cfg::kMaxStreams;
  static constexpr int kMaxRows = Cfg::kMaxRows;
  static constexpr int kModelStreams = Slots::kStreams;
  static constexpr size_t kPackedWeightFloats = Model::kPackedWeightFloats;  // a WeightPanels buffer
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr double kMaxRetentionS = Cfg::kFutureSteps * 0.1;

  static_assert(Cfg::kMultiAgent, "a multi-agent configuration (Av2MaEngineConfig)");
  static_assert(kSlots >= kMaxRows, "every row must find a slot");
  static_assert(kMaxRows <= scene::kMaxTargets, "rows come from SceneInput::target_ids");
  static_assert(Cfg::kHistorySteps == scene::kHistoryFrames, "the scene input holds T_h = 10 frames");
  static_assert(Cfg::kFrameRate == 0.1f, "AV2 timing: 10 Hz frames");

  MultiAgentWorldEngine() { Reset(); }
  MultiAgentWorldEngine(const MultiAgentWorldEngine&) = delete;
  MultiAgentWorldEngine& operator=(const MultiAgentWorldEngine&) = delete;

  // MultiAgentModel::Init statuses (kBlobVariantMismatch for a single-agent
  // blob) or kEngineBadOptions. Forgets every stream, slot and the clock.
  Status Init(const WeightBlob& blob, const MultiAgentEngineOptions& options = MultiAgentEngineOptions()) {
    return Init(blob, model::WeightPanels(), options);
  }
  // As above, with the packed weight panels from `panels` (model::WeightPanels:
  // a companion file made by codegen/sharp-pack, so Init copies nothing, or an
  // integrator buffer of kPackedWeightFloats floats Init packs into).
  Status Init(const WeightBlob& blob, const model::WeightPanels& panels, const MultiAgentEngineOptions& options = MultiAgentEngineOptions()) {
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
  const MultiAgentEngineOptions& options() const { return options_; }

  // Threads (MultiAgentModel::SetTaskRunner): the same bits for every count.
  Status SetTaskRunner(TaskRunner* runner) { return model_.SetTaskRunner(runner); }
  // Per-block timing marks (sharp/timing_hook.h): the rows' model blocks and
  // the consistency module. mark null: off (the default).
  void SetTimingHook(const TimingHook& hook) { model_.SetTimingHook(hook); }

  // Forgets every stream, every slot and the previous step's time (the
  // recovery after a real clock discontinuity, as WorldEngine::Reset).
  void Reset() {
    for (int i = 0; i < kModelStreams; ++i) model_.ResetStream(i);
    slots_.Reset();
    clock_.Reset();
  }

  Status Step(const scene::SceneInput& scene, Result* result) {
    if (result == nullptr) return Status::kInvalidArgument;
    result->time_s = scene.time_s;
    result->num_rows = 0;
    result->bad_row = -1;
    bool prepared = false;
    Status s = Accept(scene, &prepared);
    result->num_dropped = prepared ? prepared_.num_dropped : 0;
    for (int i = 0; i < result->num_dropped; ++i) result->dropped_track_ids[i] = prepared_.dropped_track_id[i];
    if (s == Status::kOk) {
      result->num_rows = scene.num_targets;
      s = PlanAndRun(scene, result);
    }
    result->status = s;
    if (s == Status::kStepNonFiniteOutput) ForgetRows(scene);
    if (s != Status::kOk) {
      PoisonAll(result);
      return s;
    }
    Commit(scene);
    Fill(result);
    return Status::kOk;
  }

  // Introspection (tests, tools).
  const WorldSlot& slot(int i) const { return slots_.slot(i); }
  int FindSlot(int64_t track_id) const { return slots_.Find(track_id); }
  const State* slot_state(int i) const {
    return i >= 0 && i < kSlots ? model_.stream_state(slots_.slot(i).stream) : nullptr;
  }
  int spare_stream(int j) const { return slots_.spare(j); }
  const Model& model() const { return model_; }
  bool has_previous_step() const { return clock_.has_previous(); }
  double previous_time_s() const { return clock_.previous_s(); }

 private:
  Status Accept(const scene::SceneInput& scene, bool* prepared) {
    if (!initialized_) return Status::kStepNotInitialized;
    const Status s = scene::PrepareScene(scene, prepared_);
    if (s != Status::kOk) return s;
    *prepared = true;
    if (scene.num_targets < 1 || scene.num_targets > kMaxRows) return Status::kStepBadRowCount;
    for (int i = 0; i < scene.num_targets; ++i) {
      for (int j = i + 1; j < scene.num_targets; ++j) {
        if (scene.target_ids[i] == scene.target_ids[j]) return Status::kEngineDuplicateTargetId;
      }
    }
    return clock_.Check(scene.time_s, prepared_.timestamp, options_.max_time_jump_s);
  }

  // kStepNonFiniteOutput: the model reset every row's stream (the spares
  // of new rows among them), so the slots of the rows that had one are
  // freed: their agents start afresh. Nothing else changes (plan, clock).
  void ForgetRows(const scene::SceneInput& scene) {
    for (int r = 0; r < scene.num_targets; ++r) {
      const int slot = slots_.Find(scene.target_ids[r]);
      if (slot >= 0) slots_.Free(slot, ResetFn{&model_});
    }
  }

  struct ResetFn {
    Model* model;
    void operator()(int stream) const { model->ResetStream(stream); }
  };

  // Records the streams a plan frees; reset at commit.
  struct Recorder {
    MultiAgentWorldEngine* self;
    void operator()(int stream) const { self->to_reset_[self->num_to_reset_++] = stream; }
  };

  // Preprocesses every row and plans the slots on plan_; runs the model.
  // Nothing of the engine's state changes here (the model leaves its streams
  // untouched when it refuses).
  Status PlanAndRun(const scene::SceneInput& scene, Result* result) {
    const int n = scene.num_targets;
    const double time_s = scene.time_s;
    plan_ = slots_;
    num_to_reset_ = 0;
    plan_.FreeStale(time_s, options_.slot_retention_s, Recorder{this});
    for (int r = 0; r < n; ++r) {
      const int slot = plan_.Find(scene.target_ids[r]);
      if (slot >= 0) plan_.Protect(slot);
    }
    Status first = Status::kOk;
    int spare = 0;
    for (int r = 0; r < n; ++r) {
      RowResult& row = result->rows[r];
      const int64_t id = scene.target_ids[r];
      row.track_id = id;
      row.new_stream = false;
      row.evicted = false;
      row.evicted_track_id = 0;
      row.slot = plan_.Find(id);
      row.status = scene::PreprocessTarget(prepared_, id, scratch_, input_[r], info_[r]);
      row.truncated = row.status == Status::kOk && info_[r].truncated;
      if (row.status != Status::kOk) {
        if (first == Status::kOk) {
          first = row.status;
          result->bad_row = r;
        }
        continue;
      }
      if (row.slot >= 0) {
        stream_[r] = plan_.slot(row.slot).stream;
        plan_.Touch(row.slot, time_s);
      } else {
        // A fresh stream (spares are always reset); it takes its slot now in
        // the plan, for real only at commit.
        stream_[r] = plan_.spare(spare);
        const int slot = plan_.Choose();  // never -1: kSlots >= kMaxRows
        if (plan_.slot(slot).used) {
          row.evicted = true;
          row.evicted_track_id = plan_.slot(slot).track_id;
        }
        to_reset_[num_to_reset_++] = plan_.Adopt(slot, id, time_s, spare);
        ++spare;
        row.slot = slot;
        row.new_stream = true;
      }
      rows_[r] = &input_[r];
    }
    if (first != Status::kOk) return first;
    const Status s = model_.Step(stream_, rows_, n, &out_);
    if (s != Status::kOk) {
      const int bad = model_.bad_row();
      result->bad_row = bad;
      if (bad >= 0 && bad < n) result->rows[bad].status = s;
    }
    return s;
  }

  void Commit(const scene::SceneInput& scene) {
    for (int i = 0; i < num_to_reset_; ++i) model_.ResetStream(to_reset_[i]);
    slots_ = plan_;
    clock_.Advance(scene.time_s, prepared_.timestamp);
  }

  static void PoisonRow(RowResult* r) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    r->origin[0] = r->origin[1] = r->theta = nan;
    for (int k = 0; k < kK; ++k) {
      r->probabilities[k] = std::numeric_limits<float>::quiet_NaN();
      for (int i = 0; i < kTf; ++i) r->trajectories[k][i][0] = r->trajectories[k][i][1] = nan;
    }
  }

  // A refused step predicts nothing; every row reports its slot as it stays.
  void PoisonAll(Result* result) const {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const float fnan = std::numeric_limits<float>::quiet_NaN();
    for (int r = 0; r < result->num_rows; ++r) {
      RowResult& row = result->rows[r];
      PoisonRow(&row);
      row.slot = slots_.Find(row.track_id);
      row.new_stream = false;
      row.evicted = false;
      row.evicted_track_id = 0;
    }
    for (int k = 0; k < kK; ++k) {
      MultiAgentWorld<Cfg>& w = result->worlds[k];
      w.probability = w.logit = fnan;
      for (int r = 0; r < kMaxRows; ++r) {
        for (int i = 0; i < kTf; ++i) w.trajectories[r][i][0] = w.trajectories[r][i][1] = nan;
      }
    }
  }

  void Fill(Result* result) const {
    const int n = result->num_rows;
    for (int r = 0; r < n; ++r) {
      RowResult& row = result->rows[r];
      const ModelInput<ModelCfg>& in = input_[r];
      row.origin[0] = static_cast<double>(in.origin[0]);
      row.origin[1] = static_cast<double>(in.origin[1]);
      row.theta = static_cast<double>(in.theta);
      FocalToWorld(&out_.y_hat[r][0][0][0], kK * kTf, in.origin, in.theta, &row.trajectories[0][0][0]);
      std::memcpy(row.probabilities, out_.probability[r], sizeof row.probabilities);
    }
    for (int k = 0; k < kK; ++k) {
      MultiAgentWorld<Cfg>& w = result->worlds[k];
      w.probability = out_.world_probability[k];
      w.logit = out_.world_pi[k];
      for (int r = 0; r < n; ++r) {
        FocalToWorld(&out_.world_y_hat[k][r][0][0], kTf, input_[r].origin, input_[r].theta, &w.trajectories[r][0][0]);
      }
      for (int r = n; r < kMaxRows; ++r) std::memset(w.trajectories[r], 0, sizeof w.trajectories[r]);
    }
  }

  Model model_;
  scene::PreparedScene prepared_;
  scene::PreprocessScratch scratch_;
  ModelInput<ModelCfg> input_[kMaxRows];
  scene::PreprocessInfo<ModelCfg> info_[kMaxRows];
  const ModelInput<ModelCfg>* rows_[kMaxRows] = {};
  int stream_[kMaxRows] = {};
  MultiAgentOutput<ModelCfg> out_;
  Slots slots_;
  Slots plan_;
  int to_reset_[kSlots + kMaxRows] = {};
  int num_to_reset_ = 0;
  StepClock clock_;
  bool initialized_ = false;
  MultiAgentEngineOptions options_;
};

}  // namespace sharp::engine
