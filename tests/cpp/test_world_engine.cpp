// WorldEngine (sharp/engine/world_engine.h): statuses, slots, heap, determinism.
//
// Weights: the fixture blob $SHARP_TESTDATA/rt_seed1.bin (random, biased).
// Scenes: a small synthetic world in AV2-like city coordinates (three lanes of
// 30 m segments along a road, vehicles driving on them, a pedestrian), sampled
// at 10 Hz; the window ending at frame e-1 has time_s = e * 0.1 as in AV2.
//
// Every bad-input test first runs good steps so that the streams hold memory,
// then compares the engine's complete state (every model stream's bytes, the
// slot table, the spare stream index and the clock) before and after the bad
// step with memcmp: step-level errors must change nothing; target-level
// errors must leave that target's stream and slot as they were while the
// other targets run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "sharp/blob/blob_loader.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine/world_frame.h"
#include "sharp/engine_config.h"
#include "sharp/model/sharp_model.h"
#include "sharp/scene/preprocess.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "support/alloc_counter.h"
#include "support/fixture_blobs.h"

namespace {

using sharp::Status;
using sharp::StatusName;
using sharp::engine::WorldEngine;
using sharp::engine::WorldEngineOptions;
using sharp::engine::WorldSlot;
using sharp::engine::WorldStepResult;
using sharp::scene::kHistoryFrames;
using sharp::scene::kLanePoints;
using sharp::scene::ObjectType;
using sharp::scene::SceneInput;

// Three slots: small enough to fill in a test.
using Cfg = sharp::Av2EngineConfig<64, 256, true, 3>;
using Engine = WorldEngine<Cfg>;
using Result = WorldStepResult<Cfg>;

// Large objects: static storage.
Engine g_engine;
Engine g_engine2;
SceneInput g_scene;
Result g_result;
Result g_result2;

// ---------------------------------------------------------------------------
// Weights

#define REQUIRE_BLOB()                                                   \
  const sharp::WeightBlob* blob = sharp::testing::BiasedFixtureBlob(); \
  SHARP_REQUIRE_FIXTURE_BLOB(blob)

// ---------------------------------------------------------------------------
// Synthetic world

constexpr double kOx = 4821.37, kOy = -1936.52;  // city-frame offset, like AV2
constexpr double kRoadHeading = 0.35;

struct SynthTrack {
  int64_t id;
  ObjectType type;
  double s0, lat, speed;  // along-road position at frame 0, lateral offset, m/s
};

const SynthTrack kTracks[] = {
    {101, ObjectType::kVehicle, 0.0, 0.0, 8.0},      {102, ObjectType::kVehicle, 25.0, 3.5, 10.0},
    {103, ObjectType::kVehicle, -20.0, -3.5, 6.0},   {104, ObjectType::kBus, 45.0, 0.0, 7.0},
    {105, ObjectType::kPedestrian, 15.0, 7.0, 1.2},  {0, ObjectType::kVehicle, -35.0, 0.0, 9.0},  // the AV
    {107, ObjectType::kCyclist, 5.0, 5.5, 4.0},
};
constexpr int kNumTracks = sizeof(kTracks) / sizeof(kTracks[0]);

void RoadPoint(double s, double lat, double* x, double* y) {
  const double c = std::cos(kRoadHeading), sn = std::sin(kRoadHeading);
  *x = kOx + s * c - lat * sn;
  *y = kOy + s * sn + lat * c;
}

// The window ending at frame end_step - 1, every track of kTracks except those
// in `omit`, 3 x 12 lane segments, the given targets.
void MakeScene(SceneInput* sc, int end_step, std::vector<int64_t> targets, std::set<int64_t> omit = {}) {
  sc->time_s = end_step * 0.1;
  sc->num_tracks = 0;
  for (const SynthTrack& t : kTracks) {
    if (omit.count(t.id)) continue;
    sharp::scene::Track& tr = sc->tracks[sc->num_tracks++];
    tr.id = t.id;
    tr.type = t.type;
    for (int k = 0; k < kHistoryFrames; ++k) {
      const int f = end_step - kHistoryFrames + k;
      sharp::scene::TrackFrame& fr = tr.frames[k];
      RoadPoint(t.s0 + t.speed * 0.1 * f, t.lat, &fr.x, &fr.y);
      fr.heading = kRoadHeading;
      fr.vx = t.speed * std::cos(kRoadHeading);
      fr.vy = t.speed * std::sin(kRoadHeading);
      fr.valid = true;
    }
  }
  sc->num_lanes = 0;
  for (int line = 0; line < 3; ++line) {
    for (int seg = 0; seg < 12; ++seg) {
      sharp::scene::LaneSegment& lane = sc->lanes[sc->num_lanes++];
      lane.id = 1000 + 100 * line + seg;
      for (int p = 0; p < kLanePoints; ++p) {
        RoadPoint(-80.0 + 30.0 * seg + 30.0 * p / (kLanePoints - 1), -3.5 + 3.5 * line, &lane.centerline[p][0],
                  &lane.centerline[p][1]);
      }
    }
  }
  sc->num_targets = static_cast<int>(targets.size());
  for (size_t i = 0; i < targets.size(); ++i) sc->target_ids[i] = targets[i];
}

sharp::scene::Track* FindTrack(SceneInput* sc, int64_t id) {
  for (int i = 0; i < sc->num_tracks; ++i) {
    if (sc->tracks[i].id == id) return &sc->tracks[i];
  }
  return nullptr;
}

// ---------------------------------------------------------------------------
// Engine state as bytes

std::vector<uint8_t> Bytes(const void* p, size_t n) {
  const uint8_t* b = static_cast<const uint8_t*>(p);
  return std::vector<uint8_t>(b, b + n);
}

void Append(std::vector<uint8_t>* out, const void* p, size_t n) {
  const uint8_t* b = static_cast<const uint8_t*>(p);
  out->insert(out->end(), b, b + n);
}

// Everything Step may change: all model streams, slots, spare, clock.
std::vector<uint8_t> EngineBytes(const Engine& e) {
  std::vector<uint8_t> out;
  for (int i = 0; i < Engine::kModelStreams; ++i) Append(&out, e.model().stream_state(i), sizeof(Engine::State));
  for (int i = 0; i < Engine::kSlots; ++i) Append(&out, &e.slot(i), sizeof(WorldSlot));
  for (int j = 0; j < Engine::kBatch; ++j) {
    const int32_t spare = e.spare_stream(j);
    Append(&out, &spare, sizeof spare);
  }
  const uint8_t has = e.has_previous_step();
  const double t = e.previous_time_s();
  Append(&out, &has, sizeof has);
  Append(&out, &t, sizeof t);
  return out;
}

// One slot: its table entry and its stream's bytes.
std::vector<uint8_t> SlotBytes(const Engine& e, int slot) {
  std::vector<uint8_t> out = Bytes(&e.slot(slot), sizeof(WorldSlot));
  Append(&out, e.slot_state(slot), sizeof(Engine::State));
  return out;
}

bool StreamIsReset(const Engine& e, int stream) {
  const uint8_t* p = reinterpret_cast<const uint8_t*>(e.model().stream_state(stream));
  for (size_t i = 0; i < sizeof(Engine::State); ++i) {
    if (p[i] != 0) return false;
  }
  return true;
}

// Initializes g_engine and runs the good steps ending at frames 9, 19 with
// targets 101, 102 (both then hold memory).
void Warm(const sharp::WeightBlob* blob, Engine* e = &g_engine) {
  ASSERT_EQ(e->Init(*blob), Status::kOk);
  for (int end : {10, 20}) {
    MakeScene(&g_scene, end, {101, 102});
    ASSERT_EQ(e->Step(g_scene, &g_result), Status::kOk);
    for (int t = 0; t < 2; ++t) ASSERT_EQ(g_result.targets[t].status, Status::kOk);
  }
}

// A step-level error: status returned and in the result, no rows, no change.
void ExpectStepRejected(Engine* e, const SceneInput& sc, Status want) {
  const std::vector<uint8_t> before = EngineBytes(*e);
  g_result.num_targets = 99;
  EXPECT_EQ(e->Step(sc, &g_result), want) << StatusName(want);
  EXPECT_EQ(g_result.status, want);
  EXPECT_EQ(g_result.num_targets, 0);
  const std::vector<uint8_t> after = EngineBytes(*e);
  ASSERT_EQ(before.size(), after.size());
  EXPECT_EQ(std::memcmp(before.data(), after.data(), before.size()), 0) << "engine state changed";
}

// ---------------------------------------------------------------------------
// Step-level statuses

TEST(WorldEngineStatus, NotInitializedAndNullResult) {
  REQUIRE_BLOB();
  static Engine fresh;
  MakeScene(&g_scene, 10, {101});
  ExpectStepRejected(&fresh, g_scene, Status::kStepNotInitialized);
  ASSERT_EQ(fresh.Init(*blob), Status::kOk);
  const std::vector<uint8_t> before = EngineBytes(fresh);
  EXPECT_EQ(fresh.Step(g_scene, static_cast<Result*>(nullptr)), Status::kInvalidArgument);
  const std::vector<uint8_t> after = EngineBytes(fresh);
  EXPECT_EQ(std::memcmp(before.data(), after.data(), before.size()), 0);
}

TEST(WorldEngineStatus, BadOptionsRejectedByInit) {
  REQUIRE_BLOB();
  static Engine e;
  for (double r : {-0.1, 10.01, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    WorldEngineOptions o;
    o.slot_retention_s = r;
    EXPECT_EQ(e.Init(*blob, o), Status::kEngineBadOptions) << r;
    EXPECT_FALSE(e.initialized());
  }
  WorldEngineOptions o;
  o.slot_retention_s = 10.0;
  EXPECT_EQ(e.Init(*blob, o), Status::kOk);
  EXPECT_EQ(e.options().slot_retention_s, 10.0);
  o.slot_retention_s = 0.0;
  o.max_time_jump_s = 2.5;
  EXPECT_EQ(e.Init(*blob, o), Status::kOk);
  EXPECT_EQ(e.options().slot_retention_s, 0.0) << "Init keeps the options it accepted";
  EXPECT_EQ(e.options().max_time_jump_s, 2.5);
}

TEST(WorldEngineStatus, NonFiniteValue) {
  REQUIRE_BLOB();
  Warm(blob);
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), 1e39};
  for (double v : bad) {
    // A bad track is dropped, not a step error (test_hardening_containment.cpp).
    MakeScene(&g_scene, 30, {101, 102});
    g_scene.lanes[7].centerline[13][1] = v;
    ExpectStepRejected(&g_engine, g_scene, Status::kSceneNonFinite);
    MakeScene(&g_scene, 30, {101, 102});
    g_scene.time_s = v;
    ExpectStepRejected(&g_engine, g_scene, Status::kSceneNonFinite);
  }
  // A value of an invalid frame is never read.
  MakeScene(&g_scene, 30, {101, 102});
  FindTrack(&g_scene, 103)->frames[2].valid = false;
  FindTrack(&g_scene, 103)->frames[2].x = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
}

TEST(WorldEngineStatus, TimestampNotIncreasing) {
  REQUIRE_BLOB();
  Warm(blob);  // previous step: time 2.0
  for (double t : {2.0, 1.0, -5.0, 2.0 + 1e-9 /* later in double, equal in float32 */}) {
    MakeScene(&g_scene, 30, {101, 102});
    g_scene.time_s = t;
    ExpectStepRejected(&g_engine, g_scene, Status::kStepTimestampNotIncreasing);
  }
  // A rejected step does not advance the clock: 3.0 is still accepted.
  MakeScene(&g_scene, 30, {101, 102});
  EXPECT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
}

TEST(WorldEngineStatus, DuplicateTrackId) {
  REQUIRE_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101, 102});
  g_scene.tracks[3].id = g_scene.tracks[5].id;
  ExpectStepRejected(&g_engine, g_scene, Status::kSceneDuplicateTrackId);
}

TEST(WorldEngineStatus, DuplicateTargetId) {
  REQUIRE_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101, 102, 101});
  ExpectStepRejected(&g_engine, g_scene, Status::kEngineDuplicateTargetId);
}

TEST(WorldEngineStatus, DegenerateLane) {
  REQUIRE_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101, 102});
  g_scene.lanes[4].centerline[10][0] = g_scene.lanes[4].centerline[9][0];
  g_scene.lanes[4].centerline[10][1] = g_scene.lanes[4].centerline[9][1];
  ExpectStepRejected(&g_engine, g_scene, Status::kSceneDegenerateLane);
}

TEST(WorldEngineStatus, CountsAboveCapacity) {
  REQUIRE_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101, 102});
  g_scene.num_tracks = sharp::scene::kMaxTracks + 1;
  ExpectStepRejected(&g_engine, g_scene, Status::kSceneTooManyTracks);
  g_scene.num_tracks = -1;
  ExpectStepRejected(&g_engine, g_scene, Status::kSceneTooManyTracks);
  MakeScene(&g_scene, 30, {101, 102});
  g_scene.num_lanes = sharp::scene::kMaxLanes + 1;
  ExpectStepRejected(&g_engine, g_scene, Status::kSceneTooManyLanes);
  MakeScene(&g_scene, 30, {101, 102});
  g_scene.num_targets = sharp::scene::kMaxTargets + 1;
  ExpectStepRejected(&g_engine, g_scene, Status::kSceneTooManyTargets);
}

TEST(WorldEngineStatus, MoreTargetsThanResultRows) {
  REQUIRE_BLOB();
  Warm(blob);
  static WorldStepResult<Cfg, 2> small;
  MakeScene(&g_scene, 30, {101, 102, 103});
  const std::vector<uint8_t> before = EngineBytes(g_engine);
  EXPECT_EQ(g_engine.Step(g_scene, &small), Status::kEngineResultTooSmall);
  EXPECT_EQ(small.status, Status::kEngineResultTooSmall);
  EXPECT_EQ(small.num_targets, 0);
  const std::vector<uint8_t> after = EngineBytes(g_engine);
  EXPECT_EQ(std::memcmp(before.data(), after.data(), before.size()), 0);
  MakeScene(&g_scene, 30, {101, 102});  // two targets fit
  EXPECT_EQ(g_engine.Step(g_scene, &small), Status::kOk);
  EXPECT_EQ(small.targets[1].status, Status::kOk);
  EXPECT_LT(sizeof small, sizeof g_result / 10);
}

TEST(WorldEngineStatus, NoLanesAtAll) {
  REQUIRE_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101, 102});
  g_scene.num_lanes = 0;
  ExpectStepRejected(&g_engine, g_scene, Status::kSceneNoLanes);
}

TEST(WorldEngineStatus, BadObjectType) {
  REQUIRE_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101, 102});
  g_scene.tracks[2].type = static_cast<ObjectType>(10);
  ExpectStepRejected(&g_engine, g_scene, Status::kSceneBadObjectType);
}

// ---------------------------------------------------------------------------
// Target-level statuses: the target's own slot and stream are untouched, the
// others run.

// Runs `sc` and checks that the rows in `bad_rows` have `want` and the other
// rows kOk; each bad target's slot (if any) is bit for bit unchanged; a new
// bad target took no slot, nobody was evicted, and the spare stream is still
// reset.
void ExpectTargetsRejected(const SceneInput& sc, const std::vector<int>& bad_rows, Status want) {
  std::vector<int> bad_slots;
  std::vector<std::vector<uint8_t>> before;
  for (int row : bad_rows) {
    bad_slots.push_back(g_engine.FindSlot(sc.target_ids[row]));
    before.push_back(bad_slots.back() >= 0 ? SlotBytes(g_engine, bad_slots.back()) : std::vector<uint8_t>());
  }
  WorldSlot slots_before[Engine::kSlots];
  for (int i = 0; i < Engine::kSlots; ++i) slots_before[i] = g_engine.slot(i);

  ASSERT_EQ(g_engine.Step(sc, &g_result), Status::kOk);
  ASSERT_EQ(g_result.num_targets, sc.num_targets);
  for (int t = 0; t < sc.num_targets; ++t) {
    bool bad = false;
    for (int row : bad_rows) bad = bad || row == t;
    if (!bad) EXPECT_EQ(g_result.targets[t].status, Status::kOk) << "row " << t;
  }
  for (size_t i = 0; i < bad_rows.size(); ++i) {
    const auto& r = g_result.targets[bad_rows[i]];
    EXPECT_EQ(r.status, want) << StatusName(r.status) << " instead of " << StatusName(want);
    EXPECT_EQ(r.track_id, sc.target_ids[bad_rows[i]]);
    EXPECT_EQ(r.slot, bad_slots[i]);
    EXPECT_EQ(r.num_others, 0);
    EXPECT_TRUE(std::isnan(r.trajectories[0][0][0]));
    if (bad_slots[i] >= 0) {
      const std::vector<uint8_t> after = SlotBytes(g_engine, bad_slots[i]);
      EXPECT_EQ(std::memcmp(before[i].data(), after.data(), after.size()), 0) << "target's stream changed";
    } else {
      EXPECT_EQ(g_engine.FindSlot(r.track_id), -1);
    }
  }
  for (int j = 0; j < Engine::kBatch; ++j) EXPECT_TRUE(StreamIsReset(g_engine, g_engine.spare_stream(j)));
  for (int i = 0; i < Engine::kSlots; ++i) {  // nobody evicted
    EXPECT_EQ(g_engine.slot(i).used, slots_before[i].used);
    EXPECT_EQ(g_engine.slot(i).track_id, slots_before[i].track_id);
  }
}

void ExpectTargetRejected(const SceneInput& sc, int bad_row, Status want) {
  ExpectTargetsRejected(sc, {bad_row}, want);
}

TEST(WorldEngineTargetStatus, TargetNotFound) {
  REQUIRE_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101, 102}, /*omit=*/{102});  // 102 has a slot but is not in the scene
  ExpectTargetRejected(g_scene, 1, Status::kSceneTargetNotFound);
  MakeScene(&g_scene, 40, {101, 102, 999});  // 999: no such track, no slot
  ExpectTargetRejected(g_scene, 2, Status::kSceneTargetNotFound);
}

TEST(WorldEngineTargetStatus, TargetNotValidAtLastFrame) {
  REQUIRE_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101, 102});
  FindTrack(&g_scene, 102)->frames[kHistoryFrames - 1].valid = false;
  ExpectTargetRejected(g_scene, 1, Status::kSceneTargetNotObserved);
  MakeScene(&g_scene, 40, {101, 102, 103});  // new target 103, not observed: takes no slot
  FindTrack(&g_scene, 103)->frames[kHistoryFrames - 1].valid = false;
  ExpectTargetRejected(g_scene, 2, Status::kSceneTargetNotObserved);
}

TEST(WorldEngineTargetStatus, NoLaneInTheTargetsBox) {
  REQUIRE_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101, 102});
  for (auto& fr : FindTrack(&g_scene, 102)->frames) fr.x += 1000.0;  // 1 km off the road
  ExpectTargetRejected(g_scene, 1, Status::kSceneNoLanes);
}

TEST(WorldEngineTargetStatus, HeadingOutOfRange) {
  REQUIRE_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101, 102});
  FindTrack(&g_scene, 102)->frames[kHistoryFrames - 1].heading = 200.0;
  ExpectTargetRejected(g_scene, 1, Status::kSceneHeadingOutOfRange);
}

TEST(WorldEngineTargetStatus, BadTargetTrack) {
  REQUIRE_BLOB();
  Warm(blob);
  // Finite float32 positions whose frame-to-frame difference would overflow
  // the model: the track is implausible (scene_input.h) and dropped. 102 gets
  // kSceneBadTrack with its stream as it was; 101 is predicted without it.
  MakeScene(&g_scene, 30, {101, 102});
  FindTrack(&g_scene, 102)->frames[0].x = -3e38;
  FindTrack(&g_scene, 102)->frames[1].x = 3e38;
  ExpectTargetsRejected(g_scene, {1}, Status::kSceneBadTrack);
  ASSERT_EQ(g_result.num_dropped, 1);
  EXPECT_EQ(g_result.dropped_track_ids[0], 102);
  for (int j = 0; j < g_result.targets[0].num_others; ++j) EXPECT_NE(g_result.targets[0].other_track_ids[j], 102);
  // The same for a new target: no slot taken, nobody evicted.
  MakeScene(&g_scene, 40, {103});
  FindTrack(&g_scene, 103)->frames[0].x = -3e38;
  FindTrack(&g_scene, 103)->frames[1].x = 3e38;
  ExpectTargetRejected(g_scene, 0, Status::kSceneBadTrack);
}

// ---------------------------------------------------------------------------
// Slot lifecycle

TEST(WorldEngineSlots, NewIdGetsAFreshStreamThenContinues) {
  REQUIRE_BLOB();
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  for (int i = 0; i < Engine::kSlots; ++i) EXPECT_FALSE(g_engine.slot(i).used);
  MakeScene(&g_scene, 10, {101});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  const auto& r = g_result.targets[0];
  ASSERT_EQ(r.status, Status::kOk);
  EXPECT_TRUE(r.new_stream);
  EXPECT_FALSE(r.evicted);
  EXPECT_EQ(r.slot, 0);
  EXPECT_EQ(g_engine.slot(0).track_id, 101);
  EXPECT_EQ(g_engine.slot(0).last_step_s, 1.0);
  EXPECT_TRUE(g_engine.slot_state(0)->has_previous);
  for (int j = 0; j < Engine::kBatch; ++j) EXPECT_TRUE(StreamIsReset(g_engine, g_engine.spare_stream(j)));
  MakeScene(&g_scene, 20, {101});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  EXPECT_FALSE(g_result.targets[0].new_stream);
  EXPECT_EQ(g_result.targets[0].slot, 0);
  EXPECT_EQ(g_engine.slot_state(0)->timestamp, 2.0f);
}

TEST(WorldEngineSlots, AbsenceUpToRetentionKeepsTheStream) {
  REQUIRE_BLOB();
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);  // retention 3 s
  MakeScene(&g_scene, 10, {101, 102});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  const int slot = g_engine.FindSlot(102);
  ASSERT_GE(slot, 0);
  const std::vector<uint8_t> kept = SlotBytes(g_engine, slot);
  for (int end : {20, 30, 35}) {  // 102 absent (not a target, not even a track at 3.5 s)
    MakeScene(&g_scene, end, {101}, end == 35 ? std::set<int64_t>{102} : std::set<int64_t>{});
    ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
    const std::vector<uint8_t> now = SlotBytes(g_engine, slot);
    EXPECT_EQ(std::memcmp(kept.data(), now.data(), kept.size()), 0) << "absent stream changed at " << end;
  }
  MakeScene(&g_scene, 40, {101, 102});  // age exactly 3.0 s: still used
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  ASSERT_EQ(g_result.targets[1].status, Status::kOk);
  EXPECT_FALSE(g_result.targets[1].new_stream);
  EXPECT_EQ(g_result.targets[1].slot, slot);
}

TEST(WorldEngineSlots, AbsenceBeyondRetentionFreesTheSlot) {
  REQUIRE_BLOB();
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  MakeScene(&g_scene, 10, {101, 102});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  const int slot = g_engine.FindSlot(102);
  const int stream = g_engine.slot(slot).stream;
  MakeScene(&g_scene, 41, {101});  // age 3.1 s > 3 s: freed at this step, stream reset
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  EXPECT_EQ(g_engine.FindSlot(102), -1);
  EXPECT_FALSE(g_engine.slot(slot).used);
  EXPECT_TRUE(StreamIsReset(g_engine, stream));
  MakeScene(&g_scene, 50, {101, 102});  // back: a fresh stream
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  ASSERT_EQ(g_result.targets[1].status, Status::kOk);
  EXPECT_TRUE(g_result.targets[1].new_stream);
  EXPECT_FALSE(g_result.targets[1].evicted);
  EXPECT_FALSE(g_result.targets[0].new_stream);
}

TEST(WorldEngineSlots, TargetLevelErrorsDoNotRefreshTheAge) {
  REQUIRE_BLOB();
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  MakeScene(&g_scene, 10, {101, 102});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  for (int end : {20, 30, 40}) {  // 102 requested but unobserved: keeps its slot, its age grows
    MakeScene(&g_scene, end, {101, 102});
    FindTrack(&g_scene, 102)->frames[kHistoryFrames - 1].valid = false;
    ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
    EXPECT_EQ(g_result.targets[1].status, Status::kSceneTargetNotObserved);
    EXPECT_GE(g_engine.FindSlot(102), 0);
  }
  MakeScene(&g_scene, 50, {101, 102});  // last success 4 s ago: fresh stream
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  EXPECT_TRUE(g_result.targets[1].new_stream);
}

TEST(WorldEngineSlots, ConfigurableRetention) {
  REQUIRE_BLOB();
  WorldEngineOptions o;
  o.slot_retention_s = 1.5;
  ASSERT_EQ(g_engine.Init(*blob, o), Status::kOk);
  MakeScene(&g_scene, 10, {101, 102});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  MakeScene(&g_scene, 25, {101});  // 102's age 1.5 s: kept
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  EXPECT_GE(g_engine.FindSlot(102), 0);
  MakeScene(&g_scene, 26, {101});  // 1.6 s: freed
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  EXPECT_EQ(g_engine.FindSlot(102), -1);
}

TEST(WorldEngineSlots, FullSlotsEvictTheLeastRecentAbsentTrackNeverAPresentOne) {
  REQUIRE_BLOB();
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);  // 3 slots
  MakeScene(&g_scene, 10, {101, 102, 103});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  for (int t = 0; t < 3; ++t) EXPECT_EQ(g_result.targets[t].slot, t);

  // 103 absent: the new 104 takes its slot (the only one not of this step).
  MakeScene(&g_scene, 20, {101, 102, 104});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  const auto& r104 = g_result.targets[2];
  ASSERT_EQ(r104.status, Status::kOk);
  EXPECT_TRUE(r104.new_stream);
  EXPECT_TRUE(r104.evicted);
  EXPECT_EQ(r104.evicted_track_id, 103);
  EXPECT_EQ(r104.slot, 2);
  EXPECT_EQ(g_engine.FindSlot(103), -1);
  for (int j = 0; j < Engine::kBatch; ++j) EXPECT_TRUE(StreamIsReset(g_engine, g_engine.spare_stream(j)));

  // Every slot belongs to a target of this step: the new 105 is not predicted,
  // and nobody loses a stream.
  MakeScene(&g_scene, 30, {101, 102, 104, 105});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  for (int t = 0; t < 3; ++t) {
    EXPECT_EQ(g_result.targets[t].status, Status::kOk);
    EXPECT_FALSE(g_result.targets[t].new_stream);
  }
  EXPECT_EQ(g_result.targets[3].status, Status::kEngineSlotsFull);
  EXPECT_EQ(g_result.targets[3].slot, -1);
  EXPECT_EQ(g_engine.FindSlot(105), -1);
  EXPECT_EQ(g_engine.FindSlot(101), 0);
  EXPECT_EQ(g_engine.FindSlot(102), 1);
  EXPECT_EQ(g_engine.FindSlot(104), 2);

  // A failing target keeps its protection: 102 requested but unobserved, 104
  // absent since 3 s (last step), 101 present: the new 105 evicts 104, not 102.
  MakeScene(&g_scene, 40, {101, 102, 105});
  FindTrack(&g_scene, 102)->frames[kHistoryFrames - 1].valid = false;
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  EXPECT_EQ(g_result.targets[1].status, Status::kSceneTargetNotObserved);
  ASSERT_EQ(g_result.targets[2].status, Status::kOk);
  EXPECT_EQ(g_result.targets[2].evicted_track_id, 104);
  EXPECT_EQ(g_engine.FindSlot(102), 1);

  // Least recently stepped first: at 5 s, 102 (last success at 3 s) and 105
  // (at 4 s) are absent; the new 106 evicts 102.
  MakeScene(&g_scene, 50, {101, 106});
  FindTrack(&g_scene, 0)->id = 106;  // the AV's track renamed: a new id
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  ASSERT_EQ(g_result.targets[1].status, Status::kOk);
  EXPECT_EQ(g_result.targets[1].evicted_track_id, 102);
  EXPECT_EQ(g_engine.FindSlot(105), 2);
}

// ---------------------------------------------------------------------------
// Outputs, heap, determinism

TEST(WorldEngineOutput, WorldFrameIsTheModelOutputRotatedBack) {
  REQUIRE_BLOB();
  using Model = sharp::SharpModel<Engine::ModelCfg>;
  static Model model;
  static sharp::scene::PreparedScene prepared;
  static sharp::scene::PreprocessScratch scratch;
  static sharp::ModelInput<Engine::ModelCfg> input;
  static sharp::scene::PreprocessInfo<Engine::ModelCfg> info;
  static sharp::ModelOutput<Engine::ModelCfg> out;
  ASSERT_EQ(model.Init(*blob), Status::kOk);
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  MakeScene(&g_scene, 10, {104});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  const auto& r = g_result.targets[0];
  ASSERT_EQ(r.status, Status::kOk);
  ASSERT_EQ(sharp::scene::PrepareScene(g_scene, prepared), Status::kOk);
  ASSERT_EQ(sharp::scene::PreprocessTarget(prepared, 104, scratch, input, info), Status::kOk);
  ASSERT_EQ(model.Step(0, input, &out), Status::kOk);
  static double want[Cfg::kNumModes][Cfg::kFutureSteps][2];
  sharp::engine::FocalToWorld(&out.y_hat[0][0][0], Cfg::kNumModes * Cfg::kFutureSteps, input.origin, input.theta,
                              &want[0][0][0]);
  EXPECT_EQ(std::memcmp(want, r.trajectories, sizeof want), 0);
  EXPECT_EQ(std::memcmp(out.probability, r.probabilities, sizeof out.probability), 0);
  EXPECT_EQ(r.num_others, input.num_agents - 1);
  EXPECT_EQ(r.num_others, kNumTracks - 1);
  static double want_others[Cfg::kFutureSteps][2];
  for (int j = 0; j < r.num_others; ++j) {
    EXPECT_EQ(r.other_track_ids[j], input.agent_ids[1 + j]);
    // y_hat_others are relative to each agent's own current position.
    sharp::engine::FocalToWorld(&out.y_hat_others[j][0][0], Cfg::kFutureSteps, input.origin, input.theta,
                                &want_others[0][0], input.x_centers[1 + j]);
    EXPECT_EQ(std::memcmp(want_others, r.others[j], sizeof want_others), 0) << "other " << j;
  }
  EXPECT_EQ(r.origin[0], static_cast<double>(static_cast<float>(g_scene.tracks[3].frames[9].x)));
  EXPECT_EQ(r.theta, static_cast<double>(static_cast<float>(kRoadHeading)));
  EXPECT_FALSE(r.truncated);
  // Sanity of the frame: the first predicted point is near the current position
  // in the world frame (random weights: within tens of metres).
  EXPECT_LT(std::hypot(r.trajectories[0][0][0] - r.origin[0], r.trajectories[0][0][1] - r.origin[1]), 100.0);
}

// Adds a standing track at road position s, lateral offset lat.
void AddStandingTrack(SceneInput* sc, int64_t id, double s, double lat) {
  sharp::scene::Track& tr = sc->tracks[sc->num_tracks++];
  tr.id = id;
  tr.type = ObjectType::kVehicle;
  for (sharp::scene::TrackFrame& fr : tr.frames) {
    RoadPoint(s, lat, &fr.x, &fr.y);
    fr.heading = kRoadHeading;
    fr.vx = fr.vy = 0.0;
    fr.valid = true;
  }
}

// The lane-outlier rule (preprocess.h): every track of the synthetic world is
// within 5 m of a lane; three more standing 11.5 m and farther from every lane
// are left out of each target's scene and counted in its row; one beyond the
// 150 m radius is no agent at all and is not counted.
TEST(WorldEngineOutput, RowsCountTheAgentsTheLaneOutlierRuleLeavesOut) {
  REQUIRE_BLOB();
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  MakeScene(&g_scene, 10, {101, 102});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  for (int t = 0; t < 2; ++t) {
    ASSERT_EQ(g_result.targets[t].status, Status::kOk);
    EXPECT_EQ(g_result.targets[t].num_outliers, 0);
    EXPECT_EQ(g_result.targets[t].num_others, kNumTracks - 1);
  }
  MakeScene(&g_scene, 20, {101, 102});
  AddStandingTrack(&g_scene, 201, 10.0, 15.0);
  AddStandingTrack(&g_scene, 202, 30.0, -20.0);
  AddStandingTrack(&g_scene, 203, 0.0, 40.0);
  AddStandingTrack(&g_scene, 204, 20.0, 400.0);
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  for (int t = 0; t < 2; ++t) {
    const auto& r = g_result.targets[t];
    ASSERT_EQ(r.status, Status::kOk);
    EXPECT_EQ(r.num_outliers, 3);
    EXPECT_EQ(r.num_others, kNumTracks - 1);
    for (int j = 0; j < r.num_others; ++j) EXPECT_LT(r.other_track_ids[j], 200);
  }
  // A row without a prediction reports none.
  MakeScene(&g_scene, 30, {999});
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  EXPECT_EQ(g_result.targets[0].status, Status::kSceneTargetNotFound);
  EXPECT_EQ(g_result.targets[0].num_outliers, 0);
}

TEST(WorldEngineFrame, BaseIsAddedBeforeTheRotation) {
  const float origin[2] = {100.0f, -50.0f};
  const float theta = static_cast<float>(M_PI / 2);  // focal x axis = world +y
  const float base[2] = {10.0f, 0.0f};
  const float offset[2] = {1.0f, 2.0f};
  double w[2];
  sharp::engine::FocalToWorld(offset, 1, origin, theta, w, base);
  EXPECT_NEAR(w[0], 100.0 - 2.0, 1e-6);
  EXPECT_NEAR(w[1], -50.0 + 11.0, 1e-6);
}

TEST(WorldEngineFrame, FocalToWorldInvertsTheRotation) {
  const float origin[2] = {4821.37f, -1936.52f};
  const float theta = 2.5f;
  const double c = std::cos(static_cast<double>(theta)), s = std::sin(static_cast<double>(theta));
  const double world[2] = {4850.0, -1900.25};
  const double dx = world[0] - origin[0], dy = world[1] - origin[1];
  const float local[2] = {static_cast<float>(dx * c + dy * s), static_cast<float>(-dx * s + dy * c)};
  double back[2];
  sharp::engine::FocalToWorld(local, 1, origin, theta, back);
  EXPECT_NEAR(back[0], world[0], 1e-5);
  EXPECT_NEAR(back[1], world[1], 1e-5);
}

// A sequence that exercises every path: new streams, continuations, absence,
// expiry, eviction, slots full, target- and step-level errors.
// Returns the heap allocations made inside Step (the scene building around it
// allocates: std::vector of targets).
uint64_t RunSequence(Engine* e, Result* res, std::vector<uint8_t>* outputs) {
  uint64_t allocations = 0;
  const int ends[] = {10, 20, 25, 30, 40, 45, 50, 60, 70, 75, 80, 90, 100, 110, 120, 125, 130, 140, 150, 160};
  int i = 0;
  for (int end : ends) {
    std::vector<int64_t> targets;
    switch (i % 4) {
      case 0: targets = {101, 102, 103}; break;
      case 1: targets = {101, 104, 0}; break;
      case 2: targets = {101, 102, 105, 107}; break;
      default: targets = {103, 999}; break;
    }
    MakeScene(&g_scene, end, targets);
    if (i % 5 == 3) FindTrack(&g_scene, 101)->frames[9].valid = false;
    if (i % 7 == 6) g_scene.time_s = 0.5;  // step-level error
    const uint64_t a0 = sharp::testing::TotalAllocations();
    e->Step(g_scene, res);
    allocations += sharp::testing::TotalAllocations() - a0;
    if (outputs != nullptr) {
      Append(outputs, &res->status, sizeof res->status);
      Append(outputs, &res->num_targets, sizeof res->num_targets);
      for (int t = 0; t < res->num_targets; ++t) {
        const auto& r = res->targets[t];
        Append(outputs, &r.status, sizeof r.status);
        Append(outputs, &r.slot, sizeof r.slot);
        Append(outputs, r.trajectories, sizeof r.trajectories);
        Append(outputs, r.probabilities, sizeof r.probabilities);
        Append(outputs, &r.num_others, sizeof r.num_others);
        Append(outputs, r.others, sizeof(double) * Cfg::kFutureSteps * 2 * static_cast<size_t>(r.num_others));
      }
    }
    ++i;
  }
  return allocations;
}

TEST(WorldEngineHeap, NoAllocationDuringSteps) {
  REQUIRE_BLOB();
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  EXPECT_EQ(RunSequence(&g_engine, &g_result, nullptr), 0u) << "heap allocations inside 20 steps";
}

TEST(WorldEngineDeterminism, TwoEnginesSameInputsSameBits) {
  REQUIRE_BLOB();
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  ASSERT_EQ(g_engine2.Init(*blob), Status::kOk);
  std::vector<uint8_t> a, b;
  RunSequence(&g_engine, &g_result, &a);
  RunSequence(&g_engine2, &g_result2, &b);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size()), 0);
  const std::vector<uint8_t> sa = EngineBytes(g_engine), sb = EngineBytes(g_engine2);
  EXPECT_EQ(std::memcmp(sa.data(), sb.data(), sa.size()), 0);
  // Init resets: the same engine replays the same bits again.
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  std::vector<uint8_t> c;
  RunSequence(&g_engine, &g_result, &c);
  EXPECT_EQ(std::memcmp(a.data(), c.data(), a.size()), 0);
}

}  // namespace
