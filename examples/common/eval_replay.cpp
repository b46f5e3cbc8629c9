// See eval_replay.h.
#include "common/eval_replay.h"

#include <cstdio>
#include <vector>

#include "common/npy.h"
#include "common/tool_files.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_engine.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "sharp_platform/clock.h"

namespace sharp::tools {
namespace {

double ElapsedMs(uint64_t t0) { return static_cast<double>(platform::MonotonicNanos() - t0) * 1e-6; }

// One engine of type E per configuration with the blob it reads, static (large).
template <class E, class Cfg>
struct StaticEngine {
  using Engine = E;
  static WeightBlob& blob() {
    static WeightBlob b;
    return b;
  }
  static Engine& eng() {
    static Engine e;
    return e;
  }
  static Status Init(const platform::AlignedFile& f) {
    Status s = LoadWeightBlob(f.data(), f.size(), Cfg::kModel, &blob());
    static model::PanelBuffer<Engine> panels;  // weights packed at Init into this buffer
    if (s == Status::kOk) s = eng().Init(blob(), panels.panels());
    return s;
  }
};

// Single-agent.
template <class Cfg>
struct SaRunner : StaticEngine<engine::WorldEngine<Cfg>, Cfg> {
  using Engine = engine::WorldEngine<Cfg>;
  using Result = engine::WorldStepResult<Cfg>;

  static void Run(const Scenario& sc, int last_time, EvalEngine* out, std::string* error) {
    static scene::SceneInput scene;
    static Result res;
    Engine& engine = SaRunner::eng();
    engine.Reset();
    const std::vector<TargetInfo> targets = ReplayTargets(sc);
    Hasher all;
    for (int t = 1; t <= last_time; ++t) {
      const int end_step = 10 * t;
      if (end_step >= sc.num_timesteps) break;
      if (!BuildWindow(sc, end_step, &scene, error)) return;
      scene.num_targets = static_cast<int>(targets.size());
      for (size_t i = 0; i < targets.size(); ++i) scene.target_ids[i] = targets[i].id;
      const uint64_t t0 = platform::MonotonicNanos();
      const Status s = engine.Step(scene, &res);
      EvalStep st;
      st.ms = ElapsedMs(t0);
      st.t = t;
      st.status = StatusName(s);
      HashStep(res, &all);
      Hasher head;
      HashStepHeader(res, &head);
      st.hash = head.h;
      for (int i = 0; i < res.num_targets; ++i) {
        const auto& r = res.targets[i];
        EvalTarget tg;
        tg.id = r.track_id;
        tg.role = targets[static_cast<size_t>(i)].role;
        tg.status = StatusName(r.status);
        Hasher h;
        HashTarget(r, &h);
        tg.hash = h.h;
        if (s == Status::kOk && r.status == Status::kOk) {
          const ScenarioTrack& tr = sc.tracks[static_cast<size_t>(targets[static_cast<size_t>(i)].track_index)];
          tg.metrics = ComputeTargetMetrics(r, GroundTruth(tr, end_step, Cfg::kFutureSteps));
        }
        st.targets.push_back(tg);
      }
      out->steps.push_back(std::move(st));
    }
    out->hash = all.h;
  }
};

// Multi-agent: as sharp_replay --multi-agent (rows without a state in the
// window's last frame sit the step out).
template <class Cfg>
struct MaRunner : StaticEngine<engine::MultiAgentWorldEngine<Cfg>, Cfg> {
  using Engine = engine::MultiAgentWorldEngine<Cfg>;
  using Result = engine::MultiAgentStepResult<Cfg>;

  static void Run(const Scenario& sc, int last_time, EvalEngine* out, std::string* error) {
    static scene::SceneInput scene;
    static Result res;
    Engine& engine = MaRunner::eng();
    engine.Reset();
    std::vector<TargetInfo> all_rows = OfficialRows(sc);
    if (all_rows.size() > static_cast<size_t>(kMaRows)) all_rows.resize(kMaRows);
    Hasher all;
    for (int t = 1; t <= last_time; ++t) {
      const int end_step = 10 * t;
      if (end_step >= sc.num_timesteps) break;
      if (!BuildWindow(sc, end_step, &scene, error)) return;
      std::vector<TargetInfo> rows;
      for (const TargetInfo& r : all_rows) {
        if (sc.tracks[static_cast<size_t>(r.track_index)].At(end_step - 1) != nullptr) rows.push_back(r);
      }
      scene.num_targets = static_cast<int>(rows.size());
      for (size_t i = 0; i < rows.size(); ++i) scene.target_ids[i] = rows[i].id;
      const uint64_t t0 = platform::MonotonicNanos();
      const Status s = engine.Step(scene, &res);
      EvalStep st;
      st.ms = ElapsedMs(t0);
      st.t = t;
      st.status = StatusName(s);
      HashMaStep(res, &all);
      Hasher head, worlds;
      HashMaStepHeader(res, &head);
      HashMaWorlds(res, &worlds);
      st.hash = head.h;
      st.worlds_hash = worlds.h;
      for (int r = 0; r < res.num_rows; ++r) {
        EvalTarget tg;
        tg.id = res.rows[r].track_id;
        tg.role = rows[static_cast<size_t>(r)].role;
        tg.status = StatusName(res.rows[r].status);
        Hasher h;
        HashMaRow(res, r, &h);
        tg.hash = h.h;
        st.targets.push_back(tg);
      }
      metrics::MaSceneMetrics m;
      int h = 0;
      if (ComputeMaStepMetrics(res, sc, rows, end_step, &m, &h)) {
        st.ma.valid = true;
        st.ma.horizon = m.horizon;
        st.ma.agents = m.num_agents;
        st.ma.missed = m.missed;
        st.ma.best_world = m.best_world;
        st.ma.avg_min_ade = m.avg_min_ade;
        st.ma.avg_min_fde = m.avg_min_fde;
        st.ma.actor_mr = m.actor_mr;
        st.ma.avg_brier_min_fde = m.avg_brier_min_fde;
      }
      out->steps.push_back(std::move(st));
    }
    out->hash = all.h;
  }
};

}  // namespace

bool LoadEvalBlob(const std::string& path, EvalBlob* blob, std::string* error) {
  blob->path = path;
  if (!platform::ReadFileAligned(path.c_str(), &blob->file)) {
    *error = path + ": cannot read";
    return false;
  }
  BlobFlags flags;
  if (!ReadBlobFlags(blob->file, &flags, error)) {
    *error = path + ": " + *error;
    return false;
  }
  blob->biased = flags.biased_interaction;
  blob->multi_agent = flags.multi_agent;
  blob->fnv = Fmt("%016llx", static_cast<unsigned long long>(Fnv1a64(blob->file.data(), blob->file.size())));
  return true;
}

bool ScenarioEvaluator::Init(const EvalBlob* sa, const EvalBlob* ma, std::string* error) {
  sa_ = sa;
  ma_ = ma;
  if (sa) {
    const Status s = sa->biased ? SaRunner<ReplayConfig<true>>::Init(sa->file) : SaRunner<ReplayConfig<false>>::Init(sa->file);
    if (s != Status::kOk) {
      *error = sa->path + ": " + StatusName(s);
      return false;
    }
  }
  if (ma) {
    const Status s =
        ma->biased ? MaRunner<MaReplayConfig<true>>::Init(ma->file) : MaRunner<MaReplayConfig<false>>::Init(ma->file);
    if (s != Status::kOk) {
      *error = ma->path + ": " + StatusName(s);
      return false;
    }
  }
  return sa || ma;
}

void ScenarioEvaluator::Evaluate(const Scenario& sc, int last_time, int ma_last_time, EvalRecord* out) {
  std::string error;
  if (sa_) {
    out->sa.present = true;
    out->sa.weights = sa_->fnv;
    if (sa_->biased) {
      SaRunner<ReplayConfig<true>>::Run(sc, last_time, &out->sa, &error);
    } else {
      SaRunner<ReplayConfig<false>>::Run(sc, last_time, &out->sa, &error);
    }
  }
  if (ma_ && error.empty()) {
    out->ma.present = true;
    out->ma.weights = ma_->fnv;
    if (ma_->biased) {
      MaRunner<MaReplayConfig<true>>::Run(sc, ma_last_time, &out->ma, &error);
    } else {
      MaRunner<MaReplayConfig<false>>::Run(sc, ma_last_time, &out->ma, &error);
    }
  }
  if (!error.empty()) out->error = error;
}

}  // namespace sharp::tools
