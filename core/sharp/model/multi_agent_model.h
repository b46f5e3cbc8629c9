// MultiAgentModel: the official multi-agent SHARP (AV2 MA benchmark) as a
// streaming step over one scene of R rows.
//
//   MultiAgentModel<Av2MaDefault> model;   // compile-time size (megabytes): static storage
//   Status s = model.Init(blob, panels);   // an MA blob (config multi_agent == 1)
//   s = model.Step(streams, rows, n, &out);  // rows[i] in its own frame, streams[i] its memory
//
// A step: each row's single-agent forward (SharpModel's row API; row 0 starts
// the decoder from mode_embed, the others from new_mode_embed), the
// consistency module across the rows, then each row's memory overwritten
// with the world-level results (docs/multi_agent.md). Contract: a refused
// step leaves output and streams untouched, except kStepNonFiniteOutput,
// which resets the rows' streams; bad_row() names the refused row (statuses
// and their order: docs/robustness.md). No heap, no exceptions, no locks;
// bit-identical for every worker count.
#pragma once

#include <cstring>

#include "sharp/model/consistency_module.h"
#include "sharp/model/consistency_trace.h"
#include "sharp/model/multi_agent_io.h"
#include "sharp/model/output_checks.h"
#include "sharp/model/sharp_model.h"

namespace sharp {

template <class Cfg>
// NOLINTNEXTLINE(cppcoreguidelines-special-member-functions): copy deleted; the implicit destructor is right
class MultiAgentModel {
 public:
  using Rows = SharpModel<Cfg>;
  using Input = ModelInput<Cfg>;
  using Output = MultiAgentOutput<Cfg>;
  using State = StreamState<Cfg>;
  using Trace = ConsistencyTrace<Cfg>;
  using Consistency = model::ConsistencyModule<Cfg>;

  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr int kMaxRows = Cfg::kMaxRows;
  static constexpr int kStreams = Cfg::kMaxStreams;
  static constexpr int kMaxWorkers = Rows::kMaxWorkers;
  static constexpr size_t kConsistencyArenaFloats = Consistency::ScratchFloats(kMaxWorkers);
  static constexpr size_t kPackedConsistencyFloats = model::PackedConsistencyWeightFloats(Rows::kDims);
  // Floats of a WeightPanels buffer: the network's panels, then the consistency module's.
  static constexpr size_t kPackedWeightFloats = Rows::kPackedWeightFloats + kPackedConsistencyFloats;

  static_assert(Cfg::kMultiAgent, "MultiAgentModel needs a multi-agent configuration (Av2MaEngineConfig)");
  static_assert(kMaxRows <= kStreams, "one stream per row");

  MultiAgentModel() = default;
  MultiAgentModel(const MultiAgentModel&) = delete;
  MultiAgentModel& operator=(const MultiAgentModel&) = delete;

  // Resolves every tensor (the single-agent network, new_mode_embed and the
  // consistency module). kBlobVariantMismatch: a single-agent blob; otherwise
  // the statuses of SharpModel::Init. `panels` as SharpModel::Init (a buffer
  // holds kPackedWeightFloats: the network's panels, then the consistency
  // module's). Stream states are not touched.
  Status Init(const WeightBlob& blob, const model::WeightPanels& panels = model::WeightPanels()) {
    initialized_ = false;
    if (!blob.loaded()) return Status::kInvalidArgument;
    if (model::CheckPanelSource(blob, panels) != Status::kOk) return Status::kBlobPanelForm;
    if (!model::HasMultiAgentTensors(blob)) return Status::kBlobVariantMismatch;
    const bool buffer = panels.companion == nullptr && (panels.buffer != nullptr || panels.buffer_floats != 0);
    if (buffer && (panels.buffer == nullptr || panels.buffer_floats < kPackedWeightFloats)) {
      return Status::kPackBufferTooSmall;
    }
    model::WeightPanels rows_panels = panels;
    if (buffer) rows_panels.buffer_floats = Rows::kPackedWeightFloats;
    const Status s = rows_.Init(blob, rows_panels);
    if (s != Status::kOk) return s;
    model::MultiAgentWeights w;
    const Status m = model::ResolveMultiAgentWeights(blob, Rows::kDims, &w);
    if (m != Status::kOk) return m;
    size_t packed = 0;
    if (panels.companion != nullptr) {
      const Status a = model::AttachPackedConsistencyWeights(blob, *panels.companion, &w.consistency);
      if (a != Status::kOk) return a;
    } else if (buffer) {
      packed = model::PackConsistencyWeights(&w.consistency, panels.buffer + Rows::kPackedWeightFloats,
                                             kPackedConsistencyFloats);
    }
    packed_used_ = packed;
    w_ = w;
    initialized_ = true;
    return Status::kOk;
  }

  bool initialized() const { return initialized_ && rows_.initialized(); }

  // Threads for Step: 1..kMaxWorkers workers, or null for serial.
  Status SetTaskRunner(TaskRunner* runner) { return rows_.SetTaskRunner(runner); }
  TaskRunner* task_runner() const { return rows_.task_runner(); }

  // Per-block timing marks (sharp/timing_hook.h): every row's model blocks
  // and the consistency module.
  void SetTimingHook(const TimingHook& hook) { rows_.SetTimingHook(hook); }
  const TimingHook& timing_hook() const { return rows_.timing_hook(); }

  // Profiling only (SharpModel::SetProfileFullTargetSets): every row's
  // target sets hold every token.
  void SetProfileFullTargetSets(bool on) { rows_.SetProfileFullTargetSets(on); }
  bool profile_full_target_sets() const { return rows_.profile_full_target_sets(); }

  // Forgets a stream's memory (out of range: ignored).
  void ResetStream(int stream) { rows_.ResetStream(stream); }
  const State* stream_state(int stream) const { return rows_.stream_state(stream); }

  // The row refused by the last Step, or -1.
  int bad_row() const { return bad_row_; }

  // Floats of packed weights Init wrote (network + consistency module).
  size_t packed_weight_floats() const { return rows_.packed_weight_floats() + packed_used_; }

  // One step of one scene: rows[i] is the input of row i in its own frame,
  // streams[i] the stream that keeps its memory.
  Status Step(const int* streams, const Input* const* rows, int num_rows, Output* out, Trace* trace = nullptr) {
    bad_row_ = -1;
    // The step-level checks here, so every loop below sees 1 <= num_rows <= kMaxRows.
    if (!initialized()) return Status::kStepNotInitialized;
    if (streams == nullptr || rows == nullptr || out == nullptr) return Status::kInvalidArgument;
    if (num_rows < 1 || num_rows > kMaxRows) return Status::kStepBadRowCount;
    const Status checked = CheckRows(streams, rows, num_rows);
    if (checked != Status::kOk) return checked;
    const int overflowed = RunRows(streams, rows, num_rows);
    if (overflowed >= 0) return RefuseNonFinite(streams, num_rows, overflowed);
    if (!RunConsistency(streams, rows, num_rows, trace) || !OverwriteMemory(streams, num_rows)) {
      return RefuseNonFinite(streams, num_rows, -1);
    }
    WriteOutputs(num_rows, out);
    return Status::kOk;
  }

 private:
  // Each row's checks in row order (docs/robustness.md); bad_row_ names the first refused.
  Status CheckRows(const int* streams, const Input* const* rows, int num_rows) {
    for (int i = 0; i < num_rows; ++i) {
      Status s = Status::kOk;
      if (rows[i] == nullptr) {
        s = Status::kInvalidArgument;
      } else if (streams[i] < 0 || streams[i] >= kStreams) {
        s = Status::kStepBadStream;
      } else {
        for (int j = 0; j < i; ++j) {
          if (streams[j] == streams[i]) s = Status::kInvalidArgument;
        }
        if (s == Status::kOk) s = rows_.CheckRow(streams[i], *rows[i]);
      }
      if (s != Status::kOk) {
        bad_row_ = i;
        return s;
      }
    }
    return Status::kOk;
  }

  // The consistency module over the rows' post-relay modes and SA outputs;
  // false when its outputs are not finite.
  bool RunConsistency(const int* streams, const Input* const* rows, int num_rows, Trace* trace) {
    for (int i = 0; i < num_rows; ++i) {
      const State& st = *rows_.stream_state(streams[i]);
      std::memcpy(x_modes_[i], st.x_mode, sizeof x_modes_[i]);
      std::memcpy(sa_y_hat_[i], row_out_[i].y_hat, sizeof sa_y_hat_[i]);
      origin_[i][0] = rows[i]->origin[0];
      origin_[i][1] = rows[i]->origin[1];
      theta_[i] = rows[i]->theta;
    }
    detail::Mark(rows_.timing_hook(), TimedBlock::kConsistencyModule, false, -1, -1, 0);
    Consistency::Forward(w_.consistency, num_rows, &x_modes_[0][0][0], origin_, theta_, &sa_y_hat_[0][0][0][0],
                         &world_y_hat_[0][0][0][0], &world_x_mode_[0][0][0], world_pi_,
                         model::Scratch(arena_, kConsistencyArenaFloats), rows_.BlockExec(), trace);
    detail::Mark(rows_.timing_hook(), TimedBlock::kConsistencyModule, true, -1, -1, 0);
    for (int k = 0; k < kK; ++k) {
      if (!model::AllFinite(&world_y_hat_[k][0][0][0], num_rows * kTf * 2) ||
          !model::AllFinite(&world_x_mode_[k][0][0], num_rows * kD)) {
        return false;
      }
    }
    return model::AllFinite(world_pi_, kK);
  }

  // Each row's memory takes the world-level trajectories (world-oriented with
  // that row's theta) and features; false when a trajectory is not finite.
  bool OverwriteMemory(const int* streams, int num_rows) {
    for (int i = 0; i < num_rows; ++i) {
      State& st = rows_.row_state(streams[i]);
      for (int k = 0; k < kK; ++k) {
        model::WorldOriented(&world_y_hat_[k][i][0][0], kTf, theta_[i], &st.glo_y_hat[k][0][0]);
        std::memcpy(st.x_mode[k], world_x_mode_[k][i], sizeof(float) * kD);
      }
      if (!model::AllFinite(&st.glo_y_hat[0][0][0], kK * kTf * 2)) return false;
    }
    return true;
  }

  void WriteOutputs(int num_rows, Output* out) const {
    std::memset(static_cast<void*>(out), 0, sizeof(Output));
    out->num_rows = num_rows;
    for (int i = 0; i < num_rows; ++i) {
      std::memcpy(out->y_hat[i], row_out_[i].y_hat, sizeof out->y_hat[i]);
      std::memcpy(out->pi[i], row_out_[i].pi, sizeof out->pi[i]);
      std::memcpy(out->probability[i], row_out_[i].probability, sizeof out->probability[i]);
    }
    for (int k = 0; k < kK; ++k) {
      std::memcpy(out->world_y_hat[k], world_y_hat_[k], sizeof(float) * static_cast<size_t>(num_rows) * kTf * 2);
    }
    std::memcpy(out->world_pi, world_pi_, sizeof out->world_pi);
    model::ModeProbabilities(world_pi_, kK, out->world_probability);
  }

  // The network overflowed in a row (bad_row) or in the consistency module
  // (-1): the rows' memories were partly overwritten, so every row's stream
  // is reset (never reused); the output is untouched.
  Status RefuseNonFinite(const int* streams, int n, int bad_row) {
    for (int i = 0; i < n; ++i) rows_.ResetStream(streams[i]);
    bad_row_ = bad_row;
    return Status::kStepNonFiniteOutput;
  }

  // Each row's single-agent step: rows on different workers when the runner
  // has several (each worker its own step buffers), else one after another
  // with the runner splitting each row's blocks. Same bits either way.
  // Returns the first row whose network overflowed (its Run wrote nothing), or -1.
  int RunRows(const int* streams, const Input* const* rows, int n) {
    TaskRunner* runner = rows_.task_runner();
    if (runner == nullptr || runner->workers() < 2 || n < 2) {
      for (int i = 0; i < n; ++i) row_status_[i] = rows_.RunRow(streams[i], *rows[i], &row_out_[i], Queries(i));
      return FirstFailedRow(n);
    }
    struct Batch {
      MultiAgentModel* self;
      const int* streams;
      const Input* const* rows;
    };
    Batch b{this, streams, rows};
    runner->ParallelFor(
        n,
        [](void* ctx, int i, int worker) {
          Batch* bt = static_cast<Batch*>(ctx);
          MultiAgentModel* m = bt->self;
          m->row_status_[i] =
              m->rows_.RunRowOnWorker(worker, bt->streams[i], *bt->rows[i], &m->row_out_[i], m->Queries(i));
        },
        &b);
    return FirstFailedRow(n);
  }

  int FirstFailedRow(int n) const {
    for (int i = 0; i < n; ++i) {
      if (row_status_[i] != Status::kOk) return i;
    }
    return -1;
  }

  // Row 0 (the reference agent) starts from mode_embed, the others from new_mode_embed.
  const float* Queries(int row) const { return row == 0 ? nullptr : w_.new_mode_embed; }

  Rows rows_;
  model::MultiAgentWeights w_{};
  bool initialized_ = false;
  int bad_row_ = -1;
  size_t packed_used_ = 0;
  ModelOutput<Cfg> row_out_[size_t{kMaxRows}];
  Status row_status_[size_t{kMaxRows}] = {};
  float x_modes_[size_t{kMaxRows}][size_t{kK}][size_t{kD}];
  float sa_y_hat_[size_t{kMaxRows}][size_t{kK}][size_t{kTf}][2];
  float origin_[size_t{kMaxRows}][2];
  float theta_[size_t{kMaxRows}];
  float world_y_hat_[size_t{kK}][size_t{kMaxRows}][size_t{kTf}][2];
  float world_x_mode_[size_t{kK}][size_t{kMaxRows}][size_t{kD}];
  float world_pi_[size_t{kK}];
  alignas(64) float arena_[kConsistencyArenaFloats];
};

}  // namespace sharp
