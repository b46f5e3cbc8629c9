// Threads: the platform's WorkerPool, and SharpModel with a TaskRunner.
//
// The engine's contract (sharp/model/sharp_model.h, docs/determinism.md):
// outputs and stream states are bit-identical for 1 and 2 workers, and for
// Step vs StepMany; no heap is used on the step path with threads on.
// Full capacity (64 agents, 256 lanes) streams on the random test checkpoint
// ($SHARP_TESTDATA/rt_seed1.bin).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "sharp/blob/blob_loader.h"
#include "sharp/engine_config.h"
#include "sharp/model/model_io.h"
#include "sharp/model/sharp_model.h"
#include "sharp/parallel.h"
#include "sharp_platform/worker_pool.h"
#include "support/alloc_counter.h"
#include "support/fixture_blobs.h"

namespace sharp {
namespace {

using Cfg = Av2EngineConfig<64, 256, true, 4>;  // full capacity, 4 streams
using Model = SharpModel<Cfg>;
using Runner = TaskRunnerFor<platform::WorkerPool>;

#define EXPECT_STATUS(expr, want) EXPECT_STREQ(StatusName(expr), StatusName(want))
#define ASSERT_STATUS(expr, want) ASSERT_STREQ(StatusName(expr), StatusName(want))

// ---------------------------------------------------------------- pool
TEST(WorkerPoolTest, RunsEveryTaskOnceOnValidWorkers) {
  platform::WorkerPool pool;
  ASSERT_TRUE(pool.Init(2));
  EXPECT_EQ(pool.workers(), 2);
  struct Ctx {
    std::atomic<int> hits[1000];
    std::atomic<int> bad_worker{0};
  };
  auto ctx = std::make_unique<Ctx>();
  for (int n : {0, 1, 2, 3, 17, 1000}) {
    for (int rep = 0; rep < 50; ++rep) {
      for (int i = 0; i < n; ++i) ctx->hits[i].store(0);
      pool.ParallelFor(
          n,
          [](void* c, int task, int worker) {
            Ctx* x = static_cast<Ctx*>(c);
            x->hits[task].fetch_add(1);
            if (worker < 0 || worker >= 2) x->bad_worker.fetch_add(1);
          },
          ctx.get());
      for (int i = 0; i < n; ++i) ASSERT_EQ(ctx->hits[i].load(), 1) << "n " << n << " task " << i;
    }
  }
  EXPECT_EQ(ctx->bad_worker.load(), 0);
  pool.Shutdown();
  EXPECT_EQ(pool.workers(), 1);
  EXPECT_TRUE(pool.Init(2, /*pin=*/true));  // again, pinned
}

TEST(WorkerPoolTest, RefusesBadThreadCounts) {
  platform::WorkerPool pool;
  EXPECT_FALSE(pool.Init(0));
  EXPECT_FALSE(pool.Init(platform::WorkerPool::kMaxThreads + 1));
  EXPECT_TRUE(pool.Init(1));  // only the caller
  std::atomic<int> count{0};
  pool.ParallelFor(
      5, [](void* c, int, int worker) { static_cast<std::atomic<int>*>(c)->fetch_add(worker == 0 ? 1 : 100); }, &count);
  EXPECT_EQ(count.load(), 5);
}

// ---------------------------------------------------------------- engine
const WeightBlob* Blob() { return testing::BiasedFixtureBlob(); }

#define REQUIRE_BLOB(ptr) SHARP_REQUIRE_FIXTURE_BLOB(ptr)

struct Lcg {
  uint64_t s;
  float Uniform(float lo, float hi) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * static_cast<float>((s >> 40) & 0xFFFFFF) / 16777216.0f;
  }
};

// A moving scene of `agents` x `lanes` rows (a few padding rows and partial
// histories), densely packed so that the target-centric sets are large.
void MakeScene(uint32_t seed, int step, int agents, int lanes, ModelInput<Cfg>* in) {
  std::memset(static_cast<void*>(in), 0, sizeof(*in));
  constexpr int T = Cfg::kHistorySteps, P = Cfg::kLanePoints;
  Lcg rng{seed * 7919ull + 11};
  in->num_agents = agents;
  in->num_lanes = lanes;
  const float shift = 1.3f * static_cast<float>(step);
  for (int n = 0; n < agents; ++n) {
    const bool valid = n == 0 || (n + step) % 11 != 5;
    const float heading = n == 0 ? 0.0f : rng.Uniform(-3.1f, 3.1f);
    const float speed = rng.Uniform(0.0f, 12.0f);
    const float cx = n == 0 ? 0.0f : rng.Uniform(-30.0f, 30.0f), cy = n == 0 ? 0.0f : rng.Uniform(-30.0f, 30.0f);
    if (!valid) continue;
    const int first = (n % 7 == 3) ? 4 : 0;
    for (int t = 0; t < T; ++t) {
      const bool v = t >= first;
      in->x_valid_mask[n][t] = v;
      const bool diff = v && t > first;
      in->x_positions_diff[n][t][0] = diff ? speed * 0.1f * std::cos(heading) : 0.0f;
      in->x_positions_diff[n][t][1] = diff ? speed * 0.1f * std::sin(heading) : 0.0f;
      in->x_velocity_diff[n][t] = diff ? 0.01f * static_cast<float>((n * 7 + t) % 11) - 0.05f : 0.0f;
      in->x_angles[n][t] = v ? heading : 0.0f;
    }
    in->x_key_valid_mask[n] = true;
    in->x_type[n] = n == 0 ? 0 : n % Cfg::kActorTypes;
    in->x_centers[n][0] = cx + (n == 0 ? 0.0f : 0.1f * shift);
    in->x_centers[n][1] = cy;
    in->agent_ids[n] = 1000 + 17 * n;
  }
  for (int m = 0; m < lanes; ++m) {
    const float cx = rng.Uniform(-52.0f, 52.0f) - shift, cy = rng.Uniform(-52.0f, 52.0f);
    const float a = rng.Uniform(-3.1f, 3.1f);
    if (m == lanes - 1 && lanes > 2) continue;  // one padding row
    for (int p = 0; p < P; ++p) {
      const float s = (static_cast<float>(p) - 9.5f) * 1.2f;
      in->lane_positions[m][p][0] = cx + s * std::cos(a);
      in->lane_positions[m][p][1] = cy + s * std::sin(a);
      in->lane_valid_mask[m][p] = !(m % 9 == 4 && p < 5);
    }
    in->lane_centers[m][0] = cx;
    in->lane_centers[m][1] = cy;
    in->lane_angles[m] = a;
    in->lane_key_valid_mask[m] = true;
    in->lane_ids[m] = 3000.0f + 0.37f * static_cast<float>(m + step / 3);
  }
  in->origin[0] = 4821.4f + shift;
  in->origin[1] = -1936.5f;
  in->theta = 0.6f + 0.05f * static_cast<float>(step);
  in->timestamp = 5.0f + 0.1f * static_cast<float>(step);
}

template <class T>
bool SameBytes(const T& a, const T& b) {
  return std::memcmp(static_cast<const void*>(&a), static_cast<const void*>(&b), sizeof(T)) == 0;
}

struct Pair {
  std::unique_ptr<Model> serial = std::make_unique<Model>();
  std::unique_ptr<Model> threaded = std::make_unique<Model>();
  platform::WorkerPool pool;
  std::unique_ptr<Runner> runner;
  bool Init(const WeightBlob& blob) {
    if (serial->Init(blob) != Status::kOk || threaded->Init(blob) != Status::kOk || !pool.Init(2)) return false;
    runner = std::make_unique<Runner>(&pool);
    return threaded->SetTaskRunner(runner.get()) == Status::kOk;
  }
};

TEST(ParallelEngineTest, OneAndTwoWorkersGiveTheSameBits) {
  const WeightBlob* blob = Blob();
  REQUIRE_BLOB(blob);
  Pair p;
  ASSERT_TRUE(p.Init(*blob));
  auto in = std::make_unique<ModelInput<Cfg>>();
  auto a = std::make_unique<ModelOutput<Cfg>>();
  auto b = std::make_unique<ModelOutput<Cfg>>();
  // Full capacity, then a typical scene and a tiny one, on one stream (first step + streaming steps).
  const int sizes[][2] = {{64, 256}, {64, 256}, {64, 256}, {40, 180}, {64, 256}, {3, 5}, {64, 256}};
  int step = 0;
  for (const auto& sz : sizes) {
    MakeScene(3, step, sz[0], sz[1], in.get());
    ASSERT_STATUS(p.serial->Step(0, *in, a.get()), Status::kOk) << step;
    ASSERT_STATUS(p.threaded->Step(0, *in, b.get()), Status::kOk) << step;
    EXPECT_TRUE(SameBytes(*a, *b)) << "outputs differ at step " << step;
    EXPECT_TRUE(SameBytes(*p.serial->stream_state(0), *p.threaded->stream_state(0))) << "state differs at " << step;
    step += 3;
  }
}

TEST(ParallelEngineTest, StepManyEqualsStepOnEachStream) {
  const WeightBlob* blob = Blob();
  REQUIRE_BLOB(blob);
  Pair p;
  ASSERT_TRUE(p.Init(*blob));
  constexpr int kN = 3;
  std::vector<std::unique_ptr<ModelInput<Cfg>>> in;
  std::vector<std::unique_ptr<ModelOutput<Cfg>>> want, got;
  for (int i = 0; i < kN; ++i) {
    in.push_back(std::make_unique<ModelInput<Cfg>>());
    want.push_back(std::make_unique<ModelOutput<Cfg>>());
    got.push_back(std::make_unique<ModelOutput<Cfg>>());
  }
  for (int step = 0; step < 3; ++step) {
    Model::StepRequest req[kN];
    for (int i = 0; i < kN; ++i) {
      MakeScene(10 + i, step * 2, i == 2 ? 40 : 64, i == 2 ? 180 : 256, in[i].get());
      ASSERT_STATUS(p.serial->Step(i, *in[i], want[i].get()), Status::kOk);
      req[i].stream = (i + 1) % kN;  // another stream order than the serial model's
      req[i].input = in[i].get();
      req[i].output = got[i].get();
    }
    // The threaded model's stream (i + 1) % kN follows serial stream i.
    ASSERT_STATUS(p.threaded->StepMany(req, kN), Status::kOk);
    for (int i = 0; i < kN; ++i) {
      EXPECT_STATUS(req[i].status, Status::kOk);
      EXPECT_TRUE(SameBytes(*want[i], *got[i])) << "step " << step << " request " << i;
      EXPECT_TRUE(SameBytes(*p.serial->stream_state(i), *p.threaded->stream_state((i + 1) % kN)));
    }
  }
  // Without threads StepMany runs the same steps one after the other.
  Model::StepRequest one[1];
  MakeScene(10, 6, 64, 256, in[0].get());
  one[0].stream = 3;
  one[0].input = in[0].get();
  one[0].output = got[0].get();
  ASSERT_STATUS(p.serial->StepMany(one, 1), Status::kOk);
  ASSERT_STATUS(p.threaded->Step(3, *in[0], want[0].get()), Status::kOk);
  EXPECT_TRUE(SameBytes(*want[0], *got[0]));
}

TEST(ParallelEngineTest, StepManyChecksEachRequest) {
  const WeightBlob* blob = Blob();
  REQUIRE_BLOB(blob);
  Pair p;
  ASSERT_TRUE(p.Init(*blob));
  auto in = std::make_unique<ModelInput<Cfg>>();
  auto out = std::make_unique<ModelOutput<Cfg>>();
  auto out2 = std::make_unique<ModelOutput<Cfg>>();
  MakeScene(1, 0, 20, 40, in.get());
  Model::StepRequest req[3];
  req[0] = {0, in.get(), out.get(), Status::kOk};
  req[1] = {9, in.get(), out2.get(), Status::kOk};  // no such stream
  req[2] = {2, in.get(), nullptr, Status::kOk};
  EXPECT_STATUS(p.threaded->StepMany(req, 3), Status::kStepBadStream);
  EXPECT_STATUS(req[0].status, Status::kOk);
  EXPECT_STATUS(req[1].status, Status::kStepBadStream);
  EXPECT_STATUS(req[2].status, Status::kInvalidArgument);
  EXPECT_TRUE(p.threaded->stream_state(0)->has_previous);
  EXPECT_FALSE(p.threaded->stream_state(2)->has_previous);
  // One stream twice: nothing runs.
  req[1].stream = 0;
  req[2].output = out2.get();
  EXPECT_STATUS(p.threaded->StepMany(req, 3), Status::kInvalidArgument);
  EXPECT_STATUS(p.threaded->StepMany(nullptr, 1), Status::kInvalidArgument);
  EXPECT_STATUS(p.threaded->StepMany(nullptr, 0), Status::kOk);
}

TEST(ParallelEngineTest, RunnerWithTooManyWorkersIsRefused) {
  platform::WorkerPool pool;
  ASSERT_TRUE(pool.Init(Model::kMaxWorkers + 1));
  Runner runner(&pool);
  auto m = std::make_unique<Model>();
  EXPECT_STATUS(m->SetTaskRunner(&runner), Status::kInvalidArgument);
  EXPECT_EQ(m->task_runner(), nullptr);
  EXPECT_STATUS(m->SetTaskRunner(nullptr), Status::kOk);
}

TEST(ParallelEngineTest, NoHeapOnTheStepPathWithThreads) {
  const WeightBlob* blob = Blob();
  REQUIRE_BLOB(blob);
  Pair p;
  ASSERT_TRUE(p.Init(*blob));
  std::vector<std::unique_ptr<ModelInput<Cfg>>> in;
  for (int i = 0; i < 4; ++i) {
    in.push_back(std::make_unique<ModelInput<Cfg>>());
    MakeScene(20 + i, 0, 64, 256, in.back().get());
  }
  auto out = std::make_unique<ModelOutput<Cfg>[]>(4);
  ASSERT_STATUS(p.threaded->Step(0, *in[0], &out[0]), Status::kOk);  // warm: the workers have run once
  testing::AllocationCounter counter;
  for (int s = 0; s < 2; ++s) {
    in[0]->timestamp += 0.5f;
    ASSERT_STATUS(p.threaded->Step(0, *in[0], &out[0]), Status::kOk);
  }
  in[0]->timestamp += 0.5f;
  Model::StepRequest req[4];
  for (int i = 0; i < 4; ++i) req[i] = {i, in[i].get(), &out[i], Status::kOk};
  ASSERT_STATUS(p.threaded->StepMany(req, 4), Status::kOk);
  EXPECT_EQ(counter.count(), 0u) << counter.bytes() << " bytes allocated on the step path";
}

}  // namespace
}  // namespace sharp
