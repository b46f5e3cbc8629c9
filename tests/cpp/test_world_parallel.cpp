// WorldEngine with a TaskRunner (targets in batches through StepMany) and the
// per-block timing hook (sharp/timing_hook.h).
//
// Bits: a stream of steps with new targets, evictions, kEngineSlotsFull and
// target-level errors gives the same results, slots and stream states with
// 1, 2 and 3 workers, and the same as an engine that runs one target after
// another (Cfg::kMaxWorkers = 1, so a batch of one: the order the slot policy
// is written in). Timing: balanced, well nested marks on every worker, every
// target's row reported, results unchanged with the hook on, no heap.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/parallel.h"
#include "sharp/timing_hook.h"
#include "sharp_platform/worker_pool.h"
#include "support/alloc_counter.h"
#include "support/fixture_blobs.h"
#include "support/hardening_world.h"

namespace sharp {
namespace {

using testing::hardening::MakeWorld;
using Runner = TaskRunnerFor<platform::WorkerPool>;

// Three slots; up to three targets' model steps at once.
struct Cfg3 : Av2EngineConfig<32, 96, true, 3> {
  static constexpr int kMaxWorkers = 3;
};
// The same network and slots, one target at a time.
struct Cfg1 : Av2EngineConfig<32, 96, true, 3> {
  static constexpr int kMaxWorkers = 1;
};

#define EXPECT_STATUS(expr, want) EXPECT_STREQ(StatusName(expr), StatusName(want))
#define ASSERT_STATUS(expr, want) ASSERT_STREQ(StatusName(expr), StatusName(want))

uint64_t Fnv(uint64_t h, const void* p, size_t n) { return testing::hardening::Fnv(h, p, n); }

// The target lists of the stream: new ids, a full table (kEngineSlotsFull),
// evictions of absent tracks, an unknown id (kSceneTargetNotFound), returns.
const std::vector<std::vector<int64_t>>& Plan() {
  static const std::vector<std::vector<int64_t>> p = {
      {101, 102, 103}, {101, 102, 104, 105, 999}, {0, 107, 101},
      {101, 102, 103, 104, 105, 0, 107}, {101}, {101, 0, 107, 102}, {103, 104}};
  return p;
}

// Hash of every row field, the slot table and every model stream after each step.
template <class Engine>
uint64_t RunStream(Engine* e, scene::SceneInput* sc, engine::WorldStepResult<Cfg3, 8>* res3,
                   engine::WorldStepResult<Cfg1, 8>* res1, std::vector<Status>* statuses) {
  uint64_t h = 1469598103934665603ull;
  int end = 30;
  for (const auto& targets : Plan()) {
    MakeWorld(sc, end, targets);
    end += 10;
    Status s;
    const void* rows;
    int n;
    if constexpr (std::is_same_v<Engine, engine::WorldEngine<Cfg3>>) {
      s = e->Step(*sc, res3);
      n = res3->num_targets;
      rows = res3->targets;
    } else {
      s = e->Step(*sc, res1);
      n = res1->num_targets;
      rows = res1->targets;
    }
    if (s != Status::kOk) return 0;
    for (int t = 0; t < n; ++t) {
      const auto& r = static_cast<const typename Engine::TargetResult*>(rows)[t];
      statuses->push_back(r.status);
      h = Fnv(h, &r.track_id, sizeof r.track_id);
      h = Fnv(h, &r.status, sizeof r.status);
      h = Fnv(h, &r.slot, sizeof r.slot);
      h = Fnv(h, &r.new_stream, sizeof r.new_stream);
      h = Fnv(h, &r.evicted, sizeof r.evicted);
      h = Fnv(h, &r.evicted_track_id, sizeof r.evicted_track_id);
      if (r.status != Status::kOk) continue;
      h = Fnv(h, r.trajectories, sizeof r.trajectories);
      h = Fnv(h, r.probabilities, sizeof r.probabilities);
      h = Fnv(h, &r.num_others, sizeof r.num_others);
      h = Fnv(h, r.others, sizeof(r.others[0]) * r.num_others);
    }
    for (int i = 0; i < Engine::kSlots; ++i) {
      const engine::WorldSlot& sl = e->slot(i);
      h = Fnv(h, &sl.track_id, sizeof sl.track_id);
      h = Fnv(h, &sl.last_step_s, sizeof sl.last_step_s);
      h = Fnv(h, &sl.used, sizeof sl.used);
      h = Fnv(h, e->slot_state(i), sizeof(*e->slot_state(i)));
    }
  }
  return h;
}

struct World {
  std::unique_ptr<engine::WorldEngine<Cfg3>> e3 = std::make_unique<engine::WorldEngine<Cfg3>>();
  std::unique_ptr<engine::WorldEngine<Cfg1>> e1 = std::make_unique<engine::WorldEngine<Cfg1>>();
  std::unique_ptr<scene::SceneInput> scene = std::make_unique<scene::SceneInput>();
  std::unique_ptr<engine::WorldStepResult<Cfg3, 8>> r3 = std::make_unique<engine::WorldStepResult<Cfg3, 8>>();
  std::unique_ptr<engine::WorldStepResult<Cfg1, 8>> r1 = std::make_unique<engine::WorldStepResult<Cfg1, 8>>();
};

TEST(WorldEngineParallel, SameBitsForEveryWorkerCountAndAsOneTargetAfterAnother) {
  const WeightBlob* blob = testing::BiasedFixtureBlob();
  SHARP_REQUIRE_FIXTURE_BLOB(blob);
  const PackedWeights* pack = testing::BiasedFixturePack();
  ASSERT_NE(pack, nullptr);
  model::WeightPanels panels;
  panels.companion = pack;
  World w;
  ASSERT_STATUS(w.e1->Init(*blob, panels), Status::kOk);
  std::vector<Status> serial_statuses;
  const uint64_t serial = RunStream(w.e1.get(), w.scene.get(), w.r3.get(), w.r1.get(), &serial_statuses);
  ASSERT_NE(serial, 0u);
  // The plan exercises what it should.
  const std::multiset<Status> seen(serial_statuses.begin(), serial_statuses.end());
  EXPECT_GT(seen.count(Status::kOk), 10u);
  EXPECT_GT(seen.count(Status::kEngineSlotsFull), 0u);
  EXPECT_GT(seen.count(Status::kSceneTargetNotFound), 0u);

  for (int workers : {1, 2, 3}) {
    SCOPED_TRACE(workers);
    platform::WorkerPool pool;
    ASSERT_TRUE(pool.Init(workers));
    Runner runner(&pool);
    ASSERT_STATUS(w.e3->Init(*blob, panels), Status::kOk);
    ASSERT_STATUS(w.e3->SetTaskRunner(workers > 1 ? &runner : nullptr), Status::kOk);
    std::vector<Status> statuses;
    EXPECT_EQ(RunStream(w.e3.get(), w.scene.get(), w.r3.get(), w.r1.get(), &statuses), serial);
    EXPECT_EQ(statuses, serial_statuses);
    ASSERT_STATUS(w.e3->SetTaskRunner(nullptr), Status::kOk);
  }
  platform::WorkerPool four;
  ASSERT_TRUE(four.Init(4));
  Runner too_many(&four);
  EXPECT_STATUS(w.e3->SetTaskRunner(&too_many), Status::kInvalidArgument);
}

// Marks into fixed arrays: no allocation inside the step.
struct Recorder {
  static constexpr int kCap = 4096;
  std::atomic<int> n{0};
  TimingMark marks[kCap];
  static void Mark(void* ctx, const TimingMark& m) {
    Recorder* r = static_cast<Recorder*>(ctx);
    const int i = r->n.fetch_add(1);
    if (i < kCap) r->marks[i] = m;
  }
};

// Every enumerator has its own name; a value outside the enumeration reads
// "unknown" (a mark from a newer library, say).
TEST(WorldEngineTiming, EveryBlockHasItsOwnNameOthersReadUnknown) {
  std::set<std::string> names;
  int known = 0;
  for (int b = 0; b < 256; ++b) {
    const std::string name = sharp::TimedBlockName(static_cast<sharp::TimedBlock>(b));
    if (name == "unknown") continue;
    ++known;
    names.insert(name);
  }
  EXPECT_EQ(known, 15) << "the 15 blocks of timing_hook.h";
  EXPECT_EQ(names.size(), 15u) << "names are distinct";
  EXPECT_STREQ(sharp::TimedBlockName(static_cast<sharp::TimedBlock>(255)), "unknown");
}

TEST(WorldEngineTiming, MarksEveryBlockBalancedPerWorkerAndChangesNothing) {
  const WeightBlob* blob = testing::BiasedFixtureBlob();
  SHARP_REQUIRE_FIXTURE_BLOB(blob);
  World w;
  platform::WorkerPool pool;
  ASSERT_TRUE(pool.Init(3));
  Runner runner(&pool);
  ASSERT_STATUS(w.e3->Init(*blob), Status::kOk);
  ASSERT_STATUS(w.e3->SetTaskRunner(&runner), Status::kOk);
  // Reference: no hook.
  std::vector<Status> st;
  const uint64_t off = RunStream(w.e3.get(), w.scene.get(), w.r3.get(), w.r1.get(), &st);
  auto rec = std::make_unique<Recorder>();
  TimingHook hook;
  hook.mark = &Recorder::Mark;
  hook.ctx = rec.get();
  ASSERT_STATUS(w.e3->Init(*blob), Status::kOk);
  w.e3->SetTimingHook(hook);
  st.clear();
  EXPECT_EQ(RunStream(w.e3.get(), w.scene.get(), w.r3.get(), w.r1.get(), &st), off);

  // One more step, recorded alone, with the heap counted.
  MakeWorld(w.scene.get(), 200, {101, 102, 103, 999});
  rec->n.store(0);
  {
    testing::AllocationCounter counter;
    ASSERT_STATUS(w.e3->Step(*w.scene, w.r3.get()), Status::kOk);
    EXPECT_EQ(counter.count(), 0u);
  }
  const int n = rec->n.load();
  ASSERT_GT(n, 0);
  ASSERT_LE(n, Recorder::kCap);
  const TimingMark* m = rec->marks;
  // The step's outer marks, from the caller.
  EXPECT_EQ(m[0].block, TimedBlock::kWorldStep);
  EXPECT_FALSE(m[0].end);
  EXPECT_EQ(m[n - 1].block, TimedBlock::kWorldStep);
  EXPECT_TRUE(m[n - 1].end);
  // Per worker, marks nest like brackets.
  std::vector<TimingMark> stack[3];
  int preprocess[4] = {0, 0, 0, 0}, frames = 0, model_steps = 0, encoders = 0, prepare = 0;
  for (int i = 0; i < n; ++i) {
    ASSERT_GE(m[i].worker, 0);
    ASSERT_LT(m[i].worker, 3);
    std::vector<TimingMark>& s = stack[m[i].worker];
    if (!m[i].end) {
      s.push_back(m[i]);
      continue;
    }
    ASSERT_FALSE(s.empty()) << TimedBlockName(m[i].block);
    EXPECT_EQ(s.back().block, m[i].block) << TimedBlockName(s.back().block) << " closed by "
                                          << TimedBlockName(m[i].block);
    EXPECT_EQ(s.back().row, m[i].row);
    EXPECT_EQ(s.back().stream, m[i].stream);
    s.pop_back();
    if (m[i].block == TimedBlock::kPreprocessTarget) {
      ASSERT_GE(m[i].row, 0);
      ASSERT_LT(m[i].row, 4);
      ++preprocess[m[i].row];
    }
    frames += m[i].block == TimedBlock::kWorldFrame;
    model_steps += m[i].block == TimedBlock::kModelStep;
    encoders += m[i].block == TimedBlock::kEncoders;
    prepare += m[i].block == TimedBlock::kPrepareScene;
  }
  for (auto& s : stack) EXPECT_TRUE(s.empty());
  for (int r = 0; r < 4; ++r) EXPECT_EQ(preprocess[r], 1) << r;
  EXPECT_EQ(prepare, 1);
  EXPECT_EQ(frames, 3);       // three targets predicted, 999 not found
  EXPECT_EQ(model_steps, 3);  // and each ran one model step
  EXPECT_EQ(encoders, 3);
  for (int r = 0; r < 3; ++r) EXPECT_STATUS(w.r3->targets[r].status, Status::kOk);
  EXPECT_STATUS(w.r3->targets[3].status, Status::kSceneTargetNotFound);
  for (int i = 0; i < n; ++i) EXPECT_STRNE(TimedBlockName(m[i].block), "unknown");
}

}  // namespace
}  // namespace sharp
