// Long streams: one hour of one-second steps (3,600) through a
// WorldEngine with 3 slots, tracks appearing and disappearing and the target
// list changing every step, so that slots are continued (a target back
// within the 3 s retention), expire (back later), are evicted (a new target,
// every slot held by a non-target) and reused. Asserted at every step:
//   * the step and every row are kOk, every output finite;
//   * each target continues its stream exactly when it had a slot younger
//     than the retention before the step, else starts a fresh one;
//   * no slot leaks: the slots' streams and the spare are a permutation of
//     the model's streams; a free slot is empty and its stream reset, the
//     spare is reset; a used slot holds memory, is at most the retention old
//     and its id appears once;
// and at the end: every kind of event happened, and a second run on another
// engine object gives the same hash of every output.
// Capacity 8 agents / 16 lanes (a step costs a few ms, dominated by the
// decoder's fixed work); about 0.75 targets per step.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <set>
#include <vector>

#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "support/fixture_blobs.h"
#include "support/hardening_world.h"

namespace {

using sharp::Status;
using sharp::StatusName;
using sharp::scene::SceneInput;
using namespace sharp::testing::hardening;

using Cfg = sharp::Av2EngineConfig<8, 16, true, 3>;
using Engine = sharp::engine::WorldEngine<Cfg>;
using Result = sharp::engine::WorldStepResult<Cfg, 3>;

Engine g_run1, g_run2;
SceneInput g_scene;
Result g_result;

constexpr int kSteps = 3600;

struct Counts {
  int rows = 0, continued = 0, fresh = 0, expired = 0, evicted = 0, appeared = 0, disappeared = 0;
};

// A small fixed LCG (the schedule must not depend on the standard library).
struct Lcg {
  uint64_t s;
  uint32_t Next() {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<uint32_t>(s >> 33);
  }
};

bool IsReset(const Engine& e, int stream) {
  const uint8_t* p = reinterpret_cast<const uint8_t*>(e.model().stream_state(stream));
  for (size_t i = 0; i < sizeof(Engine::State); ++i) {
    if (p[i] != 0) return false;
  }
  return true;
}

// One run of the whole schedule; returns the hash of every output.
uint64_t RunSchedule(Engine* e, Counts* c) {
  Lcg rng{12345};
  const std::vector<SynthTrack>& pool = Tracks();
  const int n_pool = static_cast<int>(pool.size());
  const double retention = e->options().slot_retention_s;
  std::vector<bool> was_present(n_pool, false);
  std::set<int64_t> ever_slotted;
  uint64_t h = kFnvSeed;
  for (int step = 1; step <= kSteps; ++step) {
    // Targets: 0, 1 or 3 of the pool (mean 0.75); every other track present
    // with probability 5/8, so tracks appear and disappear.
    static const int kTargetCounts[8] = {0, 0, 0, 0, 1, 1, 1, 3};
    const int n_targets = kTargetCounts[rng.Next() % 8];
    std::vector<int> targets;
    while (static_cast<int>(targets.size()) < n_targets) {
      const int k = static_cast<int>(rng.Next() % n_pool);
      bool dup = false;
      for (int t : targets) dup = dup || t == k;
      if (!dup) targets.push_back(k);
    }
    std::set<int64_t> omit;
    for (int k = 0; k < n_pool; ++k) {
      bool target = false;
      for (int t : targets) target = target || t == k;
      const bool present = target || rng.Next() % 8 < 5;
      if (!present) omit.insert(pool[k].id);
      if (present && !was_present[k]) ++c->appeared;
      if (!present && was_present[k]) ++c->disappeared;
      was_present[k] = present;
    }
    std::vector<int64_t> ids;
    for (int t : targets) ids.push_back(pool[t].id);
    MakeWorld(&g_scene, 10 * step, ids, omit);  // time_s = step seconds

    // What each target must do: continue iff its slot is younger than the retention.
    std::vector<int> expect_continue;
    for (int64_t id : ids) {
      const int slot = e->FindSlot(id);
      const bool cont = slot >= 0 && g_scene.time_s - e->slot(slot).last_step_s <= retention;
      expect_continue.push_back(cont);
      if (!cont && ever_slotted.count(id)) ++c->expired;
    }

    const Status s = e->Step(g_scene, &g_result);
    if (s != Status::kOk) {
      ADD_FAILURE() << "step " << step << ": " << StatusName(s);
      return 0;
    }
    h = Fnv(h, &g_result.num_targets, sizeof g_result.num_targets);
    for (int t = 0; t < g_result.num_targets; ++t) {
      const auto& r = g_result.targets[t];
      ++c->rows;
      if (r.status != Status::kOk) {
        ADD_FAILURE() << "step " << step << " target " << r.track_id << ": " << StatusName(r.status);
        return 0;
      }
      const bool finite = AllFinite(&r.trajectories[0][0][0], sizeof r.trajectories / sizeof(double)) &&
                          AllFinite(r.probabilities, Engine::kK) &&
                          AllFinite(&r.others[0][0][0], static_cast<size_t>(r.num_others) * Engine::kTf * 2);
      if (!finite) {
        ADD_FAILURE() << "step " << step << " target " << r.track_id << ": non-finite output under kOk";
        return 0;
      }
      if (r.new_stream == static_cast<bool>(expect_continue[t])) {
        ADD_FAILURE() << "step " << step << " target " << r.track_id << ": new_stream " << r.new_stream;
        return 0;
      }
      (r.new_stream ? c->fresh : c->continued) += 1;
      c->evicted += r.evicted;
      ever_slotted.insert(r.track_id);
      const int32_t st = static_cast<int32_t>(r.status);
      const uint8_t flags[3] = {r.new_stream, r.evicted, r.truncated};
      h = Fnv(h, &r.track_id, sizeof r.track_id);
      h = Fnv(h, &st, sizeof st);
      h = Fnv(h, &r.slot, sizeof r.slot);
      h = Fnv(h, flags, sizeof flags);
      h = Fnv(h, r.trajectories, sizeof r.trajectories);
      h = Fnv(h, r.probabilities, sizeof r.probabilities);
      h = Fnv(h, r.other_track_ids, sizeof(int64_t) * r.num_others);
      h = Fnv(h, r.others, sizeof(double) * Engine::kTf * 2 * r.num_others);
    }

    // No slot leaks.
    std::vector<int> seen(Engine::kModelStreams, 0);
    std::set<int64_t> held;
    for (int i = 0; i < Engine::kSlots; ++i) {
      const sharp::engine::WorldSlot& sl = e->slot(i);
      ++seen[sl.stream];
      if (sl.used) {
        if (!held.insert(sl.track_id).second || !(g_scene.time_s - sl.last_step_s <= retention) ||
            !e->slot_state(i)->has_previous) {
          ADD_FAILURE() << "step " << step << ": bad used slot " << i << " (track " << sl.track_id << ")";
          return 0;
        }
      } else if (sl.track_id != 0 || sl.last_step_s != 0.0 || !IsReset(*e, sl.stream)) {
        ADD_FAILURE() << "step " << step << ": free slot " << i << " not empty";
        return 0;
      }
    }
    for (int j = 0; j < Engine::kBatch; ++j) ++seen[e->spare_stream(j)];  // one spare per batch row
    for (int i = 0; i < Engine::kModelStreams; ++i) {
      if (seen[i] != 1) {
        ADD_FAILURE() << "step " << step << ": stream " << i << " held " << seen[i] << " times";
        return 0;
      }
    }
    for (int j = 0; j < Engine::kBatch; ++j) {
      if (!IsReset(*e, e->spare_stream(j))) {
        ADD_FAILURE() << "step " << step << ": spare stream " << j << " not reset";
        return 0;
      }
    }
  }
  for (int i = 0; i < Engine::kSlots; ++i) h = Fnv(h, &e->slot(i), sizeof(sharp::engine::WorldSlot));
  return h;
}

TEST(HardeningLongStream, OneHourOfStepsNoLeaksFiniteSameHashTwice) {
  const sharp::WeightBlob* blob = sharp::testing::BiasedFixtureBlob();
  SHARP_REQUIRE_FIXTURE_BLOB(blob);
  // Packed panels from the companion file (as an integrator would run it;
  // the same bits as without: GoldenBits), so 3,600 steps stay cheap.
  sharp::model::WeightPanels panels;
  panels.companion = sharp::testing::BiasedFixturePack();
  ASSERT_NE(panels.companion, nullptr);
  ASSERT_EQ(g_run1.Init(*blob, panels), Status::kOk);
  ASSERT_EQ(g_run2.Init(*blob, panels), Status::kOk);

  Counts c1, c2;
  const auto t0 = std::chrono::steady_clock::now();
  const uint64_t h1 = RunSchedule(&g_run1, &c1);
  const auto t1 = std::chrono::steady_clock::now();
  const uint64_t h2 = RunSchedule(&g_run2, &c2);
  const auto t2 = std::chrono::steady_clock::now();
  std::printf("long stream: %d steps, %d target rows (%d continued, %d fresh of which %d had had a slot, %d evictions), "
              "%d appearances, %d disappearances; run 1 %.1f s, run 2 (another engine) %.1f s; hash %016llx %016llx\n",
              kSteps, c1.rows, c1.continued, c1.fresh, c1.expired, c1.evicted, c1.appeared, c1.disappeared,
              std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count(),
              static_cast<unsigned long long>(h1), static_cast<unsigned long long>(h2));
  ASSERT_NE(h1, 0u);
  EXPECT_EQ(h1, h2) << "two runs differ";
  EXPECT_EQ(c1.rows, c2.rows);
  // Every kind of event happened, often.
  EXPECT_GT(c1.continued, 100);
  EXPECT_GT(c1.expired, 100);
  EXPECT_GT(c1.evicted, 100);
  EXPECT_GT(c1.appeared, 1000);
  EXPECT_GT(c1.disappeared, 1000);
}

}  // namespace
