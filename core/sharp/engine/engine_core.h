// EngineCore: what every world-frame engine shares, written once: the
// options and their validation, Init and Reset, the step-level checks and
// the step clock, the stream slots and their retention, the result rows'
// bookkeeping (slot fields, NaN poisoning, the focal-frame fields) and the
// introspection accessors. WorldEngine and MultiAgentWorldEngine derive from
// it and keep only their own step.
//
// Cfg names the dataset (PresetScene: scene input, preprocessing, frame
// length); Model is the network the engine steps (SharpModel or
// MultiAgentModel over Cfg with `Spares` extra streams); Slots streams are
// keyed by track id, Spares are always fresh (stream_slots.h). No heap, no
// exceptions; not thread-safe per object. Statuses: docs/robustness.md.
#pragma once

#include <cstdint>
#include <cstring>
#include <limits>

#include "sharp/blob/blob_loader.h"
#include "sharp/engine/prediction_row.h"
#include "sharp/engine/preset_scene.h"
#include "sharp/engine/step_clock.h"
#include "sharp/engine/stream_slots.h"
#include "sharp/engine/world_frame.h"
#include "sharp/model/model_io.h"
#include "sharp/model/weights.h"
#include "sharp/parallel.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "sharp/timing_hook.h"

namespace sharp::engine {

struct EngineOptions {
  // Largest age (seconds) of a slot's memory that is still used; older slots
  // are freed. Range [0, T_f x the dataset's frame length]: the model cannot
  // relay a prediction older than its horizon.
  double slot_retention_s = 3.0;
  // Largest time_s step from the previous accepted step; a larger one is a
  // clock fault (kEngineClockJump, step_clock.h). Range (0, 2 * kMaxTimeS].
  double max_time_jump_s = kDefaultMaxTimeJumpS;
};
using WorldEngineOptions = EngineOptions;
using MultiAgentEngineOptions = EngineOptions;

namespace detail {
// A model configuration with `Extra` streams beside Cfg's slots.
template <class Cfg, int Extra>
struct WithSpareStreams : Cfg {
  static constexpr int kMaxStreams = Cfg::kMaxStreams + Extra;
};
}  // namespace detail

template <class Cfg, class ModelT, int Slots, int Spares>
// NOLINTNEXTLINE(cppcoreguidelines-special-member-functions): copy deleted; the implicit destructor is right
class EngineCore {
 public:
  using Model = ModelT;
  using State = typename Model::State;
  using Scene = PresetScene<Cfg>;
  using SceneInput = typename Scene::Input;
  using SlotTable = StreamSlots<Slots, Spares>;

  static constexpr int kSlots = Slots;
  static constexpr int kModelStreams = SlotTable::kStreams;  // the slots' streams and the spares
  static constexpr size_t kPackedWeightFloats = Model::kPackedWeightFloats;  // a WeightPanels buffer
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr double kMaxRetentionS = Cfg::kFutureSteps * Scene::kFrameS;

  EngineCore() { Reset(); }
  EngineCore(const EngineCore&) = delete;
  EngineCore& operator=(const EngineCore&) = delete;

  Status Init(const WeightBlob& blob, const EngineOptions& options = EngineOptions()) {
    return Init(blob, model::WeightPanels(), options);
  }
  // Resolves the weights (the model's Init statuses; `panels`: where the
  // packed weights are, model::WeightPanels) and validates the options
  // (kEngineBadOptions). Forgets every stream, slot and the clock, also on
  // failure (memory computed with other weights is meaningless).
  Status Init(const WeightBlob& blob, const model::WeightPanels& panels,
              const EngineOptions& options = EngineOptions()) {
    Reset();
    initialized_ = false;
    if (!(options.slot_retention_s >= 0.0 && options.slot_retention_s <= kMaxRetentionS) ||
        !(options.max_time_jump_s > 0.0 && options.max_time_jump_s <= 2.0 * scene::kMaxTimeS)) {
      return Status::kEngineBadOptions;
    }
    const Status s = model_.Init(blob, panels);
    if (s != Status::kOk) return s;
    options_ = options;
    initialized_ = true;
    return Status::kOk;
  }

  bool initialized() const { return initialized_; }
  const EngineOptions& options() const { return options_; }

  // Threads (the model's SetTaskRunner): the same bits for every worker
  // count; kInvalidArgument (no change) for more than the model's kMaxWorkers.
  Status SetTaskRunner(TaskRunner* runner) { return model_.SetTaskRunner(runner); }
  TaskRunner* task_runner() const { return model_.task_runner(); }

  // Per-block timing marks (sharp/timing_hook.h): the engine's own blocks
  // and the model's. mark null: off (the default).
  void SetTimingHook(const TimingHook& hook) { model_.SetTimingHook(hook); }

  // PROFILING ONLY, never on in production (off by default; the C API has no
  // such call): every target set of every streaming row holds every token of
  // its row, whatever the geometry (SharpModel::SetProfileFullTargetSets).
  // With engine/worst_scene.h it makes the configuration's most expensive
  // step, for instruction counts and timing bounds; the predictions are then
  // not the model's. Kept by Init and Reset. A call, not an EngineOptions
  // field: the engines' sizes are the C API's compile-time constants.
  void SetProfileFullTargetSets(bool on) { model_.SetProfileFullTargetSets(on); }
  bool profile_full_target_sets() const { return model_.profile_full_target_sets(); }

  // Forgets every stream, every slot and the previous step's time; the
  // weights and options stay. The recovery after a real clock discontinuity
  // (kEngineClockJump on every step) or any other break of the sequence.
  void Reset() {
    for (int i = 0; i < kModelStreams; ++i) model_.ResetStream(i);
    slots_.Reset();
    clock_.Reset();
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

 protected:
  struct ResetStreamFn {
    Model* model;
    void operator()(int stream) const { model->ResetStream(stream); }
  };

  void Mark(TimedBlock b, bool end, int row = -1) const {
    ::sharp::detail::Mark(model_.timing_hook(), b, end, row, -1, 0);
  }
  // f() between the marks of block b.
  template <class F>
  Status Timed(TimedBlock b, F&& f) {
    Mark(b, false);
    const Status s = f();
    Mark(b, true);
    return s;
  }

  // The step-level checks, in the order docs/robustness.md lists: Init, the
  // scene (Scene::Prepare into prepared_), the row count (count_status when
  // outside [min_rows, max_rows]), duplicated target ids, the clock.
  // *prepared: Prepare accepted the scene (its dropped tracks are valid).
  Status Accept(const SceneInput& scene, int min_rows, int max_rows, Status count_status, bool* prepared) {
    if (!initialized_) return Status::kStepNotInitialized;
    Mark(TimedBlock::kPrepareScene, false);
    const Status s = Scene::Prepare(scene, prepared_);
    Mark(TimedBlock::kPrepareScene, true);
    if (s != Status::kOk) return s;
    *prepared = true;
    if (scene.num_targets < min_rows || scene.num_targets > max_rows) return count_status;
    for (int i = 0; i < scene.num_targets; ++i) {
      for (int j = i + 1; j < scene.num_targets; ++j) {
        if (scene.target_ids[i] == scene.target_ids[j]) return Status::kEngineDuplicateTargetId;
      }
    }
    return clock_.Check(scene.time_s, prepared_.timestamp, options_.max_time_jump_s);
  }

  // The tracks Prepare dropped, into a result (none when it refused the scene).
  template <class Result>
  void ReportDropped(bool prepared, Result* result) const {
    result->num_dropped = prepared ? prepared_.num_dropped : 0;
    for (int i = 0; i < result->num_dropped; ++i) result->dropped_track_ids[i] = prepared_.dropped_track_id[i];
  }

  // The start of an accepted step on a slot table (the engine's, or a plan's
  // copy): slots older than the retention are freed (free(stream) forgets
  // their memory), the slots of this step's targets are protected.
  template <class FreeFn>
  void BeginSlots(SlotTable& table, const SceneInput& scene, FreeFn&& free) const {
    table.FreeStale(scene.time_s, options_.slot_retention_s, free);
    for (int t = 0; t < scene.num_targets; ++t) {
      // cppcheck-suppress shadowFunction ; the local slot index, named as in the rest of this file
      const int slot = table.Find(scene.target_ids[t]);
      if (slot >= 0) table.Protect(slot);
    }
  }

  using Row = PredictionRow<Cfg>;

  // A row before its step.
  static void BeginRow(Row* r, int64_t track_id, int slot) {
    r->track_id = track_id;
    r->slot = slot;
    r->new_stream = false;
    r->evicted = false;
    r->evicted_track_id = 0;
    r->truncated = false;
    r->num_outliers = 0;
  }

  // A new track that ran on spare j takes `slot` of `table` (Choose's
  // answer), evicting its track if it has one; returns the stream to reset.
  static int AdoptSlot(SlotTable& table, int slot, Row* r, double time_s, int j) {
    if (table.slot(slot).used) {
      r->evicted = true;
      r->evicted_track_id = table.slot(slot).track_id;
    }
    r->slot = slot;
    r->new_stream = true;
    return table.Adopt(slot, r->track_id, time_s, j);
  }

  // A row without a prediction: its frame, modes and probabilities NaN.
  static void PoisonModes(Row* r) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    r->origin[0] = r->origin[1] = r->theta = nan;
    for (int k = 0; k < kK; ++k) {
      r->probabilities[k] = std::numeric_limits<float>::quiet_NaN();
      for (int i = 0; i < kTf; ++i) r->trajectories[k][i][0] = r->trajectories[k][i][1] = nan;
    }
  }

  // A row's focal frame and its K modes in the world frame (double from the
  // float32 model values, world_frame.h).
  template <class Input>
  static void FillModes(Row* r, const Input& in, const float* y_hat, const float* probability) {
    r->origin[0] = static_cast<double>(in.origin[0]);
    r->origin[1] = static_cast<double>(in.origin[1]);
    r->theta = static_cast<double>(in.theta);
    FocalToWorld(y_hat, kK * kTf, in.origin, in.theta, &r->trajectories[0][0][0]);
    std::memcpy(r->probabilities, probability, sizeof r->probabilities);
  }

  Model model_;
  typename Scene::Prepared prepared_;
  typename Scene::Scratch scratch_;
  SlotTable slots_;
  StepClock clock_;
  bool initialized_ = false;
  EngineOptions options_;
};

}  // namespace sharp::engine
