// WorldEngine: the deterministic world-frame step API of sharp-embedded.
//
//   static WorldEngine<Cfg> engine;               // compile-time size (megabytes): static storage
//   static WorldEngine<Cfg>::SceneInput scene;    // filled by the integrator every step
//   static WorldStepResult<Cfg, 16> result;       // 16 target rows (size it to the target list)
//   Status s = engine.Init(blob, panels);         // once (EngineOptions optional)
//   s = engine.Step(scene, &result);              // every observation window (e.g. 1 s)
//
// One Step prepares the scene once, then for every target in
// SceneInput::target_ids order preprocesses it in its own frame, steps its
// stream (one stream per track id, in slots: engine_core.h, stream_slots.h)
// and converts the outputs to the world frame (world_frame.h). A refused
// step changes nothing; a bad track is dropped and named; a target's error
// is in its row (statuses, their order, the slot policy: docs/robustness.md).
// No heap, no exceptions, no locks; not thread-safe per object; the same bits
// for every run, object and worker count.
#pragma once

#include <cstdint>
#include <cstring>

#include "sharp/engine/engine_core.h"
#include "sharp/engine/prediction_row.h"
#include "sharp/engine/world_frame.h"
#include "sharp/model/model_io.h"
#include "sharp/model/sharp_model.h"
#include "sharp/scene/preprocess.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "sharp/timing_hook.h"

namespace sharp::engine {

// The result of one target: its prediction row and the other agents.
template <class Cfg>
struct WorldTargetResult : PredictionRow<Cfg> {
  static constexpr int kOthers = Cfg::kMaxAgents - 1;

  // The other agents the model saw, in token order (SceneInput track order),
  // one trajectory each (the auxiliary predictor's y_hat_others, which the
  // official model outputs relative to each agent's own current position;
  // here absolute), world frame.
  int32_t num_others;
  int64_t other_track_ids[size_t{kOthers}];
  double others[size_t{kOthers}][Cfg::kFutureSteps][2];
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
  WorldTargetResult<Cfg> targets[size_t{MaxRows}];  // row i: target_ids[i]
};

namespace detail {
// Targets whose model steps run together (SharpModel::StepMany): one per
// worker of the largest TaskRunner (Cfg::kMaxWorkers, default 2); each has a
// spare stream beside the slots.
template <class Cfg>
inline constexpr int kBatchOf = ::sharp::detail::MaxWorkersOf<Cfg>::value;
template <class Cfg>
using WorldModelCfg = WithSpareStreams<Cfg, kBatchOf<Cfg>>;
}  // namespace detail

template <class Cfg>
using WorldEngineCore = EngineCore<Cfg, SharpModel<detail::WorldModelCfg<Cfg>>, Cfg::kMaxStreams, detail::kBatchOf<Cfg>>;

template <class Cfg>
class WorldEngine : public WorldEngineCore<Cfg> {
  using Core = WorldEngineCore<Cfg>;

 public:
  using typename Core::Model;
  using typename Core::SceneInput;
  using ModelCfg = detail::WorldModelCfg<Cfg>;
  using Result = WorldStepResult<Cfg>;  // the default (64 rows); Step takes any row count
  using TargetResult = WorldTargetResult<Cfg>;
  static constexpr int kBatch = detail::kBatchOf<Cfg>;

  // One step (see the top of this file).
  template <int MaxRows>
  Status Step(const SceneInput& scene, WorldStepResult<Cfg, MaxRows>* result) {
    return this->Timed(TimedBlock::kWorldStep, [&] { return StepRows(scene, result); });
  }

 private:
  using Core::slots_;
  using Core::model_;

  template <int MaxRows>
  Status StepRows(const SceneInput& scene, WorldStepResult<Cfg, MaxRows>* result) {
    if (result == nullptr) return Status::kInvalidArgument;
    bool prepared = false;
    const Status accepted = this->Accept(scene, 0, MaxRows, Status::kEngineResultTooSmall, &prepared);
    result->time_s = scene.time_s;
    this->ReportDropped(prepared, result);
    result->status = accepted;
    result->num_targets = accepted == Status::kOk ? scene.num_targets : 0;
    if (accepted != Status::kOk) return accepted;
    this->clock_.Advance(scene.time_s, this->prepared_.timestamp);
    this->BeginSlots(slots_, scene, typename Core::ResetStreamFn{&model_});
    for (int t = 0; t < scene.num_targets;) t = StepBatch(scene, t, result->targets);
    return Status::kOk;
  }

  // Targets from `first` in one batch of up to kBatch: preprocess each
  // (serial), run their model steps together (StepMany: one per worker),
  // then decide slots and fill rows in target order. The slot table changes
  // only in that last, serial phase, in the order one target after another
  // would use, so batching changes no decision (Choose depends on the free
  // and unprotected slots only, and every slot a batch steps on is
  // protected). Returns the first target of the next batch.
  int StepBatch(const SceneInput& scene, int first, TargetResult* rows) {
    int nb = 0, spares = 0, t = first;
    for (; t < scene.num_targets && nb < kBatch; ++t) {
      const int stream = BeginTarget(scene.target_ids[t], t, nb, spares, &rows[t]);
      if (stream < 0) continue;
      requests_[nb] = typename Model::StepRequest{stream, &inputs_[nb], &outputs_[nb], Status::kOk};
      rows_[nb++] = t;
    }
    this->Mark(TimedBlock::kTargetBatch, false);
    model_.StepMany(requests_, nb);
    this->Mark(TimedBlock::kTargetBatch, true);
    spares = 0;
    for (int b = 0; b < nb; ++b) CommitTarget(b, rows_[b], scene.time_s, &spares, &rows[rows_[b]]);
    return t;
  }

  // A target's row before its model step; preprocesses it into batch row b.
  // Returns the stream to step (its slot's, or the next spare for a new
  // target), or -1 when the row is final already (an error).
  int BeginTarget(int64_t id, int row, int b, int& spares, TargetResult* r) {
    this->BeginRow(r, id, slots_.Find(id));
    this->PoisonModes(r);
    r->num_others = 0;
    this->Mark(TimedBlock::kPreprocessTarget, false, row);
    const Status s = Core::Scene::Preprocess(this->prepared_, id, this->scratch_, inputs_[b], infos_[b]);
    this->Mark(TimedBlock::kPreprocessTarget, true, row);
    if (s != Status::kOk) {
      r->status = s;
      return -1;
    }
    r->truncated = infos_[b].truncated;
    r->num_outliers = infos_[b].num_outliers;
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
    if (r->slot >= 0) {
      r->status = s;
      if (s != Status::kOk) return;
      slots_.Touch(r->slot, time_s);
    } else {
      const int spare = (*spares)++;
      const int slot = slots_.Choose();
      if (slot < 0 || s != Status::kOk) {
        // Taken by an earlier target of this batch; the spare's step (if it
        // succeeded) is undone. A failed step left the spare untouched.
        if (s == Status::kOk) model_.ResetStream(slots_.spare(spare));
        r->status = slot < 0 ? Status::kEngineSlotsFull : s;
        return;
      }
      // Commit only on success: the spare and the slot swap streams.
      model_.ResetStream(this->AdoptSlot(slots_, slot, r, time_s, spare));
      r->status = Status::kOk;
    }
    this->Mark(TimedBlock::kWorldFrame, false, row);
    Fill(r, b);
    this->Mark(TimedBlock::kWorldFrame, true, row);
  }

  void Fill(TargetResult* r, int b) const {
    const ModelInput<ModelCfg>& in = inputs_[b];
    const ModelOutput<ModelCfg>& out = outputs_[b];
    this->FillModes(r, in, &out.y_hat[0][0][0], out.probability);
    const int n = in.num_agents - 1;
    r->num_others = n;
    for (int j = 0; j < n; ++j) {
      r->other_track_ids[j] = in.agent_ids[1 + j];
      // Relative to that agent's own current position (world_frame.h).
      FocalToWorld(&out.y_hat_others[j][0][0], Core::kTf, in.origin, in.theta, &r->others[j][0][0],
                   in.x_centers[1 + j]);
    }
  }

  // One per batch row.
  ModelInput<ModelCfg> inputs_[size_t{kBatch}];
  scene::PreprocessInfo<ModelCfg> infos_[size_t{kBatch}];
  ModelOutput<ModelCfg> outputs_[size_t{kBatch}];
  typename Model::StepRequest requests_[size_t{kBatch}];
  int rows_[size_t{kBatch}] = {};
};

}  // namespace sharp::engine
