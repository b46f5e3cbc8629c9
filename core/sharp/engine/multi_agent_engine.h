// MultiAgentWorldEngine: the world-frame step API of the multi-agent SHARP
// model (AV2 MA benchmark): K jointly consistent "worlds" for a list of agents.
//
//   using Cfg = sharp::Av2MaEngineConfig<64, 256, 8>;  // 8 rows; 8 stream slots
//   static MultiAgentWorldEngine<Cfg> engine;          // compile-time size: static storage
//   Status s = engine.Init(blob);                      // an MA blob (multi_agent == 1)
//   s = engine.Step(scene, &result);                   // rows = scene.target_ids, in order
//   result.worlds[k].trajectories[r][i]                // world k, row r, world frame
//
// Row 0 is the reference agent (official: the focal agent), rows 1.. the
// others. Streams follow the agent, not the row, so agents may join, leave
// and reorder. A bad row refuses the whole step, which changes nothing (the
// step is planned on a copy of the slot table, committed only when the model
// accepted every row). Statuses: docs/robustness.md; join/leave and the
// official equivalence: docs/multi_agent.md. No heap, no exceptions; not
// thread-safe per object; the same bits for every worker count.
#pragma once

#include <cstdint>
#include <cstring>
#include <limits>

#include "sharp/engine/engine_core.h"
#include "sharp/engine/prediction_row.h"
#include "sharp/engine/world_frame.h"
#include "sharp/model/model_io.h"
#include "sharp/model/multi_agent_io.h"
#include "sharp/model/multi_agent_model.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"

namespace sharp::engine {

// One row (agent) of a step: its single-agent modes and probabilities.
template <class Cfg>
using MultiAgentRowResult = PredictionRow<Cfg>;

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
  MultiAgentRowResult<Cfg> rows[size_t{kMaxRows}];
  MultiAgentWorld<Cfg> worlds[size_t{kK}];
};

namespace detail {
// One spare stream per row beside the slots.
template <class Cfg>
using MultiAgentModelCfg = WithSpareStreams<Cfg, Cfg::kMaxRows>;
}  // namespace detail

template <class Cfg>
using MultiAgentEngineCore =
    EngineCore<Cfg, MultiAgentModel<detail::MultiAgentModelCfg<Cfg>>, Cfg::kMaxStreams, Cfg::kMaxRows>;

template <class Cfg>
class MultiAgentWorldEngine : public MultiAgentEngineCore<Cfg> {
  using Core = MultiAgentEngineCore<Cfg>;

 public:
  using typename Core::Model;
  using typename Core::SceneInput;
  using ModelCfg = detail::MultiAgentModelCfg<Cfg>;
  using Result = MultiAgentStepResult<Cfg>;
  using RowResult = MultiAgentRowResult<Cfg>;
  using Slots = typename Core::SlotTable;
  using Core::kK;
  using Core::kTf;
  static constexpr int kMaxRows = Cfg::kMaxRows;

  static_assert(Cfg::kMultiAgent, "a multi-agent configuration (Av2MaEngineConfig)");
  static_assert(Core::kSlots >= kMaxRows, "every row must find a slot");
  static_assert(kMaxRows <= scene::kMaxTargets, "rows come from SceneInput::target_ids");

  Status Step(const SceneInput& scene, Result* result) {
    return this->Timed(TimedBlock::kWorldStep, [&] { return StepRows(scene, result); });
  }

 private:
  using Core::model_;
  using Core::prepared_;
  using Core::slots_;

  Status StepRows(const SceneInput& scene, Result* result) {
    if (result == nullptr) return Status::kInvalidArgument;
    result->time_s = scene.time_s;
    result->num_rows = 0;
    result->bad_row = -1;
    bool prepared = false;
    Status s = this->Accept(scene, 1, kMaxRows, Status::kStepBadRowCount, &prepared);
    this->ReportDropped(prepared, result);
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

  // kStepNonFiniteOutput: the model reset every row's stream (the spares
  // of new rows among them), so the slots of the rows that had one are
  // freed: their agents start afresh. Nothing else changes (plan, clock).
  void ForgetRows(const SceneInput& scene) {
    for (int r = 0; r < scene.num_targets; ++r) {
      const int slot = slots_.Find(scene.target_ids[r]);
      if (slot >= 0) slots_.Free(slot, typename Core::ResetStreamFn{&model_});
    }
  }

  // Records the streams a plan frees; reset at commit.
  struct Recorder {
    MultiAgentWorldEngine* self;
    void operator()(int stream) const { self->to_reset_[self->num_to_reset_++] = stream; }
  };

  // Preprocesses every row and plans the slots on plan_; runs the model.
  // Nothing of the engine's state changes here (the model leaves its streams
  // untouched when it refuses).
  Status PlanAndRun(const SceneInput& scene, Result* result) {
    const int n = scene.num_targets;
    plan_ = slots_;
    num_to_reset_ = 0;
    this->BeginSlots(plan_, scene, Recorder{this});
    Status first = Status::kOk;
    int spare = 0;
    for (int r = 0; r < n; ++r) {
      const Status s = PlanRow(scene, r, &spare, &result->rows[r]);
      if (s != Status::kOk && first == Status::kOk) {
        first = s;
        result->bad_row = r;
      }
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

  // Row r: preprocessed in its own frame, its stream chosen on the plan (its
  // slot's, or the next spare, which takes its slot in the plan only).
  Status PlanRow(const SceneInput& scene, int r, int* spare, RowResult* row) {
    const int64_t id = scene.target_ids[r];
    this->BeginRow(row, id, plan_.Find(id));
    row->status = Core::Scene::Preprocess(prepared_, id, this->scratch_, input_[r], info_[r]);
    if (row->status != Status::kOk) return row->status;
    row->truncated = info_[r].truncated;
    row->num_outliers = info_[r].num_outliers;
    if (row->slot >= 0) {
      stream_[r] = plan_.slot(row->slot).stream;
      plan_.Touch(row->slot, scene.time_s);
    } else {
      stream_[r] = plan_.spare(*spare);  // spares are always reset: a fresh stream
      to_reset_[num_to_reset_++] = this->AdoptSlot(plan_, plan_.Choose(), row, scene.time_s, *spare);
      ++*spare;  // Choose never fails: kSlots >= kMaxRows
    }
    rows_[r] = &input_[r];
    return Status::kOk;
  }

  void Commit(const SceneInput& scene) {
    for (int i = 0; i < num_to_reset_; ++i) model_.ResetStream(to_reset_[i]);
    slots_ = plan_;
    this->clock_.Advance(scene.time_s, prepared_.timestamp);
  }

  // A refused step predicts nothing; every row reports its slot as it stays.
  void PoisonAll(Result* result) const {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const float fnan = std::numeric_limits<float>::quiet_NaN();
    for (int r = 0; r < result->num_rows; ++r) {
      RowResult& row = result->rows[r];
      const bool truncated = row.truncated;
      const int32_t num_outliers = row.num_outliers;
      this->BeginRow(&row, row.track_id, slots_.Find(row.track_id));
      row.truncated = truncated;
      row.num_outliers = num_outliers;
      this->PoisonModes(&row);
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
    for (int r = 0; r < n; ++r) this->FillModes(&result->rows[r], input_[r], &out_.y_hat[r][0][0][0], out_.probability[r]);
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

  ModelInput<ModelCfg> input_[size_t{kMaxRows}];
  scene::PreprocessInfo<ModelCfg> info_[size_t{kMaxRows}];
  const ModelInput<ModelCfg>* rows_[size_t{kMaxRows}] = {};
  int stream_[size_t{kMaxRows}] = {};
  MultiAgentOutput<ModelCfg> out_;
  Slots plan_;
  int to_reset_[Core::kSlots + kMaxRows] = {};
  int num_to_reset_ = 0;
};

}  // namespace sharp::engine
