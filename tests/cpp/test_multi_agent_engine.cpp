// MultiAgentWorldEngine (sharp/engine/multi_agent_engine.h): statuses, atomic
// refusals, agents joining and leaving, slots, heap, determinism, and
// equality with MultiAgentModel driven directly when the row list is fixed.
//
// Weights: $SHARP_TESTDATA/rt_ma_seed4.bin (random MA checkpoint, seed 4,
// biased; made by tests/make_test_blobs.sh) and rt_seed1.bin (single-agent).
// Scenes: a synthetic road in AV2-like city coordinates (three lanes of 30 m
// segments, vehicles on them, a pedestrian, a cyclist), 10 Hz, the window
// ending at frame e-1 at time_s = e * 0.1 as in AV2.
//
// A refused step must leave the engine's complete state (every model stream's
// bytes, the slot table, the spare streams and the clock) bit for bit as it
// was: compared with memcmp before and after.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "sharp/blob/blob_loader.h"
#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_frame.h"
#include "sharp/engine_config.h"
#include "sharp/model/multi_agent_model.h"
#include "sharp/parallel.h"
#include "sharp/scene/preprocess.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"
#include "sharp_platform/worker_pool.h"
#include "support/alloc_counter.h"
#include "support/blob_builder.h"
#include "support/fixture_blobs.h"

namespace {

using sharp::Status;
using sharp::StatusName;
using sharp::engine::MultiAgentWorldEngine;
using sharp::engine::WorldSlot;
using sharp::scene::kHistoryFrames;
using sharp::scene::kLanePoints;
using sharp::scene::ObjectType;
using sharp::scene::SceneInput;

// 4 rows, 5 slots: small enough to fill and evict in a test.
using Cfg = sharp::Av2MaEngineConfig<16, 48, 4, true, 5>;
using Engine = MultiAgentWorldEngine<Cfg>;
using Result = sharp::engine::MultiAgentStepResult<Cfg>;
constexpr int kK = Engine::kK, kTf = Engine::kTf;

// Large objects: static storage.
Engine g_engine;
Engine g_engine2;
SceneInput g_scene;
Result g_result;
Result g_result2;

// ---------------------------------------------------------------------------
// Weights

const sharp::WeightBlob* MaBlob() {
  static sharp::platform::AlignedFile file;
  static sharp::WeightBlob blob;
  static int state = 0;  // 0 untried, 1 ok, 2 missing
  if (state == 0) {
    state = 2;
    const char* dir = std::getenv("SHARP_TESTDATA");
    if (dir != nullptr) {
      const std::string path = std::string(dir) + "/rt_ma_seed4.bin";
      if (sharp::platform::ReadFileAligned(path.c_str(), &file) &&
          sharp::LoadWeightBlob(file.data(), file.size(), Cfg::kModel, &blob) == Status::kOk) {
        state = 1;
      }
    }
  }
  return state == 1 ? &blob : nullptr;
}

#define REQUIRE_MA_BLOB()                                    \
  const sharp::WeightBlob* blob = MaBlob();                  \
  if (blob == nullptr) GTEST_SKIP() << "SHARP_TESTDATA/rt_ma_seed4.bin not available " \
                                       "(made by the make_test_blobs ctest fixture)"

// ---------------------------------------------------------------------------
// Synthetic world

constexpr double kOx = 4821.37, kOy = -1936.52;
constexpr double kRoadHeading = 0.35;

struct SynthTrack {
  int64_t id;
  ObjectType type;
  double s0, lat, speed;  // along-road position at frame 0, lateral offset, m/s
};

const SynthTrack kTracks[] = {
    {101, ObjectType::kVehicle, 0.0, 0.0, 8.0},     {102, ObjectType::kVehicle, 25.0, 3.5, 10.0},
    {103, ObjectType::kVehicle, -20.0, -3.5, 6.0},  {104, ObjectType::kBus, 45.0, 0.0, 7.0},
    {105, ObjectType::kPedestrian, 15.0, 7.0, 1.2}, {0, ObjectType::kVehicle, -35.0, 0.0, 9.0},  // the AV
    {107, ObjectType::kCyclist, 5.0, 5.5, 4.0},     {108, ObjectType::kVehicle, 60.0, 0.0, 0.0},  // standing
};

void RoadPoint(double s, double lat, double* x, double* y) {
  const double c = std::cos(kRoadHeading), sn = std::sin(kRoadHeading);
  *x = kOx + s * c - lat * sn;
  *y = kOy + s * sn + lat * c;
}

// The window ending at frame end_step - 1 with every track, 3 x 12 lanes, the given rows.
void MakeScene(SceneInput* sc, int end_step, const std::vector<int64_t>& rows) {
  sc->time_s = end_step * 0.1;
  sc->num_tracks = 0;
  for (const SynthTrack& t : kTracks) {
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
  sc->num_targets = static_cast<int>(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) sc->target_ids[i] = rows[i];
}

sharp::scene::Track* FindTrack(SceneInput* sc, int64_t id) {
  for (int i = 0; i < sc->num_tracks; ++i) {
    if (sc->tracks[i].id == id) return &sc->tracks[i];
  }
  return nullptr;
}

// ---------------------------------------------------------------------------
// Bytes

void Append(std::vector<uint8_t>* out, const void* p, size_t n) {
  const uint8_t* b = static_cast<const uint8_t*>(p);
  out->insert(out->end(), b, b + n);
}

// Everything Step may change: all model streams, slots, spares, clock.
std::vector<uint8_t> EngineBytes(const Engine& e) {
  std::vector<uint8_t> out;
  for (int i = 0; i < Engine::kModelStreams; ++i) Append(&out, e.model().stream_state(i), sizeof(Engine::State));
  for (int i = 0; i < Engine::kSlots; ++i) Append(&out, &e.slot(i), sizeof(WorldSlot));
  for (int j = 0; j < Engine::kMaxRows; ++j) {
    const int32_t s = e.spare_stream(j);
    Append(&out, &s, sizeof s);
  }
  const uint8_t has = e.has_previous_step();
  const double t = e.previous_time_s();
  Append(&out, &has, sizeof has);
  Append(&out, &t, sizeof t);
  return out;
}

std::vector<uint8_t> StreamBytes(const Engine& e, int stream) {
  std::vector<uint8_t> out;
  Append(&out, e.model().stream_state(stream), sizeof(Engine::State));
  return out;
}

bool StreamIsReset(const Engine& e, int stream) {
  const uint8_t* p = reinterpret_cast<const uint8_t*>(e.model().stream_state(stream));
  for (size_t i = 0; i < sizeof(Engine::State); ++i) {
    if (p[i] != 0) return false;
  }
  return true;
}

// The result's fields (no padding bytes).
void AppendResult(const Result& r, std::vector<uint8_t>* out) {
  const int32_t st = static_cast<int32_t>(r.status);
  Append(out, &st, sizeof st);
  Append(out, &r.time_s, sizeof r.time_s);
  Append(out, &r.num_rows, sizeof r.num_rows);
  Append(out, &r.bad_row, sizeof r.bad_row);
  for (int i = 0; i < r.num_rows; ++i) {
    const auto& row = r.rows[i];
    const int32_t rs = static_cast<int32_t>(row.status);
    const uint8_t flags[3] = {row.new_stream, row.evicted, row.truncated};
    Append(out, &row.track_id, sizeof row.track_id);
    Append(out, &rs, sizeof rs);
    Append(out, &row.slot, sizeof row.slot);
    Append(out, flags, sizeof flags);
    Append(out, &row.evicted_track_id, sizeof row.evicted_track_id);
    Append(out, row.origin, sizeof row.origin);
    Append(out, &row.theta, sizeof row.theta);
    Append(out, row.trajectories, sizeof row.trajectories);
    Append(out, row.probabilities, sizeof row.probabilities);
  }
  for (int k = 0; k < kK; ++k) {
    Append(out, &r.worlds[k].probability, sizeof(float));
    Append(out, &r.worlds[k].logit, sizeof(float));
    Append(out, r.worlds[k].trajectories, sizeof(double) * kTf * 2 * static_cast<size_t>(r.num_rows));
  }
}

void ExpectOkStep(Engine* e, const SceneInput& sc, Result* r) {
  ASSERT_EQ(e->Step(sc, r), Status::kOk) << StatusName(r->status) << " bad row " << r->bad_row;
  ASSERT_EQ(r->num_rows, sc.num_targets);
  ASSERT_EQ(r->bad_row, -1);
  for (int i = 0; i < r->num_rows; ++i) ASSERT_EQ(r->rows[i].status, Status::kOk) << "row " << i;
}

// Init, then steps at t = 1, 2 s with rows {101, 102}.
void Warm(const sharp::WeightBlob* blob, Engine* e = &g_engine) {
  ASSERT_EQ(e->Init(*blob), Status::kOk);
  for (int end : {10, 20}) {
    MakeScene(&g_scene, end, {101, 102});
    ExpectOkStep(e, g_scene, &g_result);
  }
}

// A refused step: status returned and in the result, bad_row as given,
// nothing predicted, state unchanged.
void ExpectRefused(Engine* e, const SceneInput& sc, Status want, int bad_row) {
  const std::vector<uint8_t> before = EngineBytes(*e);
  EXPECT_EQ(e->Step(sc, &g_result), want) << StatusName(want);
  EXPECT_EQ(g_result.status, want);
  EXPECT_EQ(g_result.bad_row, bad_row);
  if (bad_row >= 0) {
    EXPECT_EQ(g_result.num_rows, sc.num_targets);
    EXPECT_EQ(g_result.rows[bad_row].status, want);
    for (int r = 0; r < g_result.num_rows; ++r) {
      EXPECT_EQ(g_result.rows[r].track_id, sc.target_ids[r]);
      EXPECT_TRUE(std::isnan(g_result.rows[r].trajectories[0][0][0]));
      EXPECT_EQ(g_result.rows[r].slot, e->FindSlot(sc.target_ids[r]));
      EXPECT_FALSE(g_result.rows[r].new_stream);
    }
    EXPECT_TRUE(std::isnan(g_result.worlds[0].probability));
    EXPECT_TRUE(std::isnan(g_result.worlds[kK - 1].trajectories[0][0][1]));
  } else {
    EXPECT_EQ(g_result.num_rows, 0);
  }
  const std::vector<uint8_t> after = EngineBytes(*e);
  ASSERT_EQ(before.size(), after.size());
  EXPECT_EQ(std::memcmp(before.data(), after.data(), before.size()), 0) << "engine state changed";
}

// ---------------------------------------------------------------------------
// Initialisation

TEST(MultiAgentEngineStatus, NotInitializedNullResultBadOptionsAndWrongVariant) {
  static Engine fresh;
  MakeScene(&g_scene, 10, {101});
  EXPECT_EQ(fresh.Step(g_scene, nullptr), Status::kInvalidArgument);
  EXPECT_EQ(fresh.Step(g_scene, &g_result), Status::kStepNotInitialized);
  EXPECT_EQ(g_result.status, Status::kStepNotInitialized);
  REQUIRE_MA_BLOB();
  sharp::engine::MultiAgentEngineOptions bad;
  bad.slot_retention_s = 10.5;
  EXPECT_EQ(fresh.Init(*blob, bad), Status::kEngineBadOptions);
  bad.slot_retention_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(fresh.Init(*blob, bad), Status::kEngineBadOptions);
  EXPECT_FALSE(fresh.initialized());
  const sharp::WeightBlob* sa = sharp::testing::BiasedFixtureBlob();
  if (sa != nullptr) {
    EXPECT_EQ(fresh.Init(*sa), Status::kBlobVariantMismatch);
    EXPECT_FALSE(fresh.initialized());
  }
  EXPECT_EQ(fresh.Init(*blob), Status::kOk);
}

// ---------------------------------------------------------------------------
// Step-level refusals

TEST(MultiAgentEngineStatus, StepLevelRefusalsChangeNothing) {
  REQUIRE_MA_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {});
  ExpectRefused(&g_engine, g_scene, Status::kStepBadRowCount, -1);
  MakeScene(&g_scene, 30, {101, 102, 103, 104, 107});  // kMaxRows = 4
  ExpectRefused(&g_engine, g_scene, Status::kStepBadRowCount, -1);
  MakeScene(&g_scene, 30, {101, 102, 101});
  ExpectRefused(&g_engine, g_scene, Status::kEngineDuplicateTargetId, -1);
  MakeScene(&g_scene, 20, {101, 102});  // same time as the last accepted step
  ExpectRefused(&g_engine, g_scene, Status::kStepTimestampNotIncreasing, -1);
  MakeScene(&g_scene, 30, {101, 102});
  g_scene.lanes[3].centerline[5][1] = std::numeric_limits<double>::quiet_NaN();
  ExpectRefused(&g_engine, g_scene, Status::kSceneNonFinite, -1);
  MakeScene(&g_scene, 30, {101, 102});
  g_scene.tracks[2].id = g_scene.tracks[1].id;
  ExpectRefused(&g_engine, g_scene, Status::kSceneDuplicateTrackId, -1);
  // The engine still steps normally afterwards.
  MakeScene(&g_scene, 30, {101, 102});
  ExpectOkStep(&g_engine, g_scene, &g_result);
}

// ---------------------------------------------------------------------------
// Row-level refusals: the whole step is refused, the row is named.

TEST(MultiAgentEngineStatus, UnknownIdRefusesTheStepAndNamesTheRow) {
  REQUIRE_MA_BLOB();
  Warm(blob);
  // 103 would be new: it must take no slot; 999 is unknown.
  MakeScene(&g_scene, 30, {101, 103, 999, 102});
  ExpectRefused(&g_engine, g_scene, Status::kSceneTargetNotFound, 2);
  EXPECT_EQ(g_result.rows[0].status, Status::kOk);
  EXPECT_EQ(g_result.rows[1].status, Status::kOk);
  EXPECT_EQ(g_result.rows[3].status, Status::kOk);
  EXPECT_EQ(g_engine.FindSlot(103), -1);
  for (int j = 0; j < Engine::kMaxRows; ++j) EXPECT_TRUE(StreamIsReset(g_engine, g_engine.spare_stream(j)));
  // Every bad row gets its own status; bad_row is the first.
  MakeScene(&g_scene, 30, {101, 998, 102, 999});
  FindTrack(&g_scene, 102)->frames[kHistoryFrames - 1].valid = false;
  ExpectRefused(&g_engine, g_scene, Status::kSceneTargetNotFound, 1);
  EXPECT_EQ(g_result.rows[2].status, Status::kSceneTargetNotObserved);
  EXPECT_EQ(g_result.rows[3].status, Status::kSceneTargetNotFound);
}

// The lane-outlier rule (preprocess.h): three tracks standing 11.5 m and
// farther from every lane are left out of each row's scene and counted in its
// row (none in the synthetic world itself; a refused step keeps the count of
// the rows it preprocessed, as it keeps `truncated`).
// Weights that overflow (every weight matrix scaled by 1e20; the loader takes
// any finite values): the model refuses the step with kStepNonFiniteOutput,
// the engine names the row (or -1: the consistency module's worlds) and frees
// the rows' slots, so the agents start afresh; nothing is committed.
TEST(MultiAgentEngineStatus, NonFiniteOutputNamesTheRowAndFreesTheSlots) {
  static sharp::testing::AlignedBuffer bytes = [] {
    sharp::testing::BlobSpec spec = sharp::testing::MakeValidSpec(Cfg::kModel, 9);
    for (sharp::testing::TensorEntrySpec& t : spec.tensors) {
      if (t.name.size() > 7 && t.name.compare(t.name.size() - 7, 7, ".weight") == 0) {
        for (float& v : t.values) v *= 1e20f;
      }
    }
    return sharp::testing::Serialize(spec);
  }();
  static sharp::WeightBlob poisoned;
  ASSERT_EQ(sharp::LoadWeightBlob(bytes.data(), bytes.size(), Cfg::kModel, &poisoned), Status::kOk);
  static Engine e;
  ASSERT_EQ(e.Init(poisoned), Status::kOk);
  MakeScene(&g_scene, 20, {101, 102});
  EXPECT_EQ(e.Step(g_scene, &g_result), Status::kStepNonFiniteOutput);
  EXPECT_GE(g_result.bad_row, -1);
  EXPECT_LT(g_result.bad_row, 2);
  if (g_result.bad_row >= 0) EXPECT_EQ(g_result.rows[g_result.bad_row].status, Status::kStepNonFiniteOutput);
  EXPECT_LT(e.FindSlot(101), 0);
  EXPECT_LT(e.FindSlot(102), 0);
  // The same again: a refused step leaves nothing that changes the next one.
  EXPECT_EQ(e.Step(g_scene, &g_result), Status::kStepNonFiniteOutput);
  EXPECT_LT(e.FindSlot(101), 0);
}

TEST(MultiAgentEngineRows, RowsCountTheAgentsTheLaneOutlierRuleLeavesOut) {
  REQUIRE_MA_BLOB();
  Warm(blob);
  for (int r = 0; r < 2; ++r) EXPECT_EQ(g_result.rows[r].num_outliers, 0);
  auto add_far_tracks = [](SceneInput* sc) {
    const double at[3][2] = {{10.0, 15.0}, {30.0, -20.0}, {0.0, 40.0}};  // road position, lateral offset
    for (int i = 0; i < 3; ++i) {
      sharp::scene::Track& tr = sc->tracks[sc->num_tracks++];
      tr.id = 201 + i;
      tr.type = ObjectType::kVehicle;
      for (sharp::scene::TrackFrame& fr : tr.frames) {
        RoadPoint(at[i][0], at[i][1], &fr.x, &fr.y);
        fr.heading = kRoadHeading;
        fr.vx = fr.vy = 0.0;
        fr.valid = true;
      }
    }
  };
  MakeScene(&g_scene, 30, {101, 102});
  add_far_tracks(&g_scene);
  ExpectOkStep(&g_engine, g_scene, &g_result);
  for (int r = 0; r < 2; ++r) EXPECT_EQ(g_result.rows[r].num_outliers, 3) << "row " << r;
  MakeScene(&g_scene, 40, {101, 999});
  add_far_tracks(&g_scene);
  ExpectRefused(&g_engine, g_scene, Status::kSceneTargetNotFound, 1);
  EXPECT_EQ(g_result.rows[0].num_outliers, 3);
  EXPECT_EQ(g_result.rows[1].num_outliers, 0);
}

TEST(MultiAgentEngineStatus, ReferenceRowAndHeadingAndModelChecks) {
  REQUIRE_MA_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101, 102});
  FindTrack(&g_scene, 101)->frames[kHistoryFrames - 1].valid = false;
  ExpectRefused(&g_engine, g_scene, Status::kSceneTargetNotObserved, 0);
  MakeScene(&g_scene, 30, {101, 102});
  FindTrack(&g_scene, 102)->frames[kHistoryFrames - 1].heading = 200.0;
  ExpectRefused(&g_engine, g_scene, Status::kSceneHeadingOutOfRange, 1);
  // Finite float32 positions whose frame difference would overflow the
  // model: 102's track is implausible (scene_input.h) and dropped, so row 1
  // (its row) is bad and refuses the step; the new row 103 takes no slot.
  MakeScene(&g_scene, 30, {101, 102, 103});
  FindTrack(&g_scene, 102)->frames[0].x = -3e38;
  FindTrack(&g_scene, 102)->frames[1].x = 3e38;
  ExpectRefused(&g_engine, g_scene, Status::kSceneBadTrack, 1);
  EXPECT_EQ(g_result.num_dropped, 1);
  EXPECT_EQ(g_result.dropped_track_ids[0], 102);
  EXPECT_EQ(g_engine.FindSlot(103), -1);
  // Time is not consumed by refusals: t = 3 s still steps.
  MakeScene(&g_scene, 30, {101, 102});
  ExpectOkStep(&g_engine, g_scene, &g_result);
}

// ---------------------------------------------------------------------------
// Joining and leaving

TEST(MultiAgentEngineRows, JoinGetsAFreshStreamOthersContinue) {
  REQUIRE_MA_BLOB();
  Warm(blob);
  const int s101 = g_engine.FindSlot(101), s102 = g_engine.FindSlot(102);
  ASSERT_GE(s101, 0);
  ASSERT_GE(s102, 0);
  MakeScene(&g_scene, 30, {101, 102, 103});
  ExpectOkStep(&g_engine, g_scene, &g_result);
  EXPECT_FALSE(g_result.rows[0].new_stream);
  EXPECT_FALSE(g_result.rows[1].new_stream);
  EXPECT_TRUE(g_result.rows[2].new_stream);
  EXPECT_FALSE(g_result.rows[2].evicted);
  EXPECT_EQ(g_result.rows[0].slot, s101);
  EXPECT_EQ(g_result.rows[1].slot, s102);
  const int s103 = g_engine.FindSlot(103);
  EXPECT_EQ(g_result.rows[2].slot, s103);
  EXPECT_NE(s103, s101);
  EXPECT_NE(s103, s102);
  EXPECT_EQ(g_engine.slot(s103).last_step_s, 3.0);
  // The spares are fresh again; the new stream has memory now.
  for (int j = 0; j < Engine::kMaxRows; ++j) EXPECT_TRUE(StreamIsReset(g_engine, g_engine.spare_stream(j)));
  EXPECT_FALSE(StreamIsReset(g_engine, g_engine.slot(s103).stream));
  // Outputs are finite, probabilities sum to 1.
  double psum = 0.0;
  for (int k = 0; k < kK; ++k) {
    psum += g_result.worlds[k].probability;
    for (int r = 0; r < 3; ++r) ASSERT_TRUE(std::isfinite(g_result.worlds[k].trajectories[r][kTf - 1][0]));
  }
  EXPECT_NEAR(psum, 1.0, 1e-5);
}

TEST(MultiAgentEngineRows, LeaveKeepsTheStreamForTheRetentionThenFreesIt) {
  REQUIRE_MA_BLOB();
  Warm(blob);  // 101, 102 stepped at t = 2 s
  const int s102 = g_engine.FindSlot(102);
  const std::vector<uint8_t> mem102 = StreamBytes(g_engine, g_engine.slot(s102).stream);
  // 102 leaves for t = 3, 4, 5 s (age 3 s <= retention): slot and memory kept.
  for (int end : {30, 40, 50}) {
    MakeScene(&g_scene, end, {101});
    ExpectOkStep(&g_engine, g_scene, &g_result);
    ASSERT_EQ(g_engine.FindSlot(102), s102);
    EXPECT_EQ(StreamBytes(g_engine, g_engine.slot(s102).stream), mem102);
  }
  // At t = 6 s its memory is 4 s old: freed at the start of the step, so it
  // rejoins with a fresh stream.
  MakeScene(&g_scene, 60, {101, 102});
  ExpectOkStep(&g_engine, g_scene, &g_result);
  EXPECT_TRUE(g_result.rows[1].new_stream);
  EXPECT_FALSE(g_result.rows[0].new_stream);
}

TEST(MultiAgentEngineRows, RejoinWithinRetentionContinuesAndRowOrderFollowsTheAgent) {
  REQUIRE_MA_BLOB();
  Warm(blob);
  MakeScene(&g_scene, 30, {101});
  ExpectOkStep(&g_engine, g_scene, &g_result);
  // 102 returns after 2 s, now as the reference row: its memory continues.
  const int s102 = g_engine.FindSlot(102);
  MakeScene(&g_scene, 40, {102, 101});
  ExpectOkStep(&g_engine, g_scene, &g_result);
  EXPECT_FALSE(g_result.rows[0].new_stream);
  EXPECT_FALSE(g_result.rows[1].new_stream);
  EXPECT_EQ(g_result.rows[0].slot, s102);
  EXPECT_EQ(g_engine.slot(s102).last_step_s, 4.0);
}

TEST(MultiAgentEngineRows, NewAgentEvictsTheLeastRecentAbsentOneNeverARow) {
  REQUIRE_MA_BLOB();
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  MakeScene(&g_scene, 10, {101, 102, 103, 104});
  ExpectOkStep(&g_engine, g_scene, &g_result);
  MakeScene(&g_scene, 20, {101, 105});  // 105 takes the last free slot
  ExpectOkStep(&g_engine, g_scene, &g_result);
  EXPECT_FALSE(g_result.rows[1].evicted);
  for (int i = 0; i < Engine::kSlots; ++i) ASSERT_TRUE(g_engine.slot(i).used);
  const int s102 = g_engine.FindSlot(102), s103 = g_engine.FindSlot(103);
  // 102, 103, 104 last stepped at 1 s: 107 takes the lowest of them (ties)
  // unless it is a row; 102 is a row here, so 103 goes.
  MakeScene(&g_scene, 30, {102, 107, 101});
  ExpectOkStep(&g_engine, g_scene, &g_result);
  EXPECT_TRUE(g_result.rows[1].new_stream);
  EXPECT_TRUE(g_result.rows[1].evicted);
  EXPECT_EQ(g_result.rows[1].evicted_track_id, 103);
  EXPECT_EQ(g_result.rows[1].slot, s103);
  EXPECT_EQ(g_engine.FindSlot(103), -1);
  EXPECT_EQ(g_engine.FindSlot(102), s102);
  for (int j = 0; j < Engine::kMaxRows; ++j) EXPECT_TRUE(StreamIsReset(g_engine, g_engine.spare_stream(j)));
  // Two newcomers in one step take two different slots (104 and 105 go: both
  // older than 101/102/107).
  MakeScene(&g_scene, 40, {0, 108});
  ExpectOkStep(&g_engine, g_scene, &g_result);
  EXPECT_TRUE(g_result.rows[0].evicted && g_result.rows[1].evicted);
  EXPECT_NE(g_result.rows[0].slot, g_result.rows[1].slot);
  EXPECT_EQ(g_result.rows[0].evicted_track_id, 104);
  EXPECT_EQ(g_result.rows[1].evicted_track_id, 105);
}

TEST(MultiAgentEngineRows, StaleSlotOfARowStartsAfresh) {
  REQUIRE_MA_BLOB();
  sharp::engine::MultiAgentEngineOptions opt;
  opt.slot_retention_s = 1.0;
  ASSERT_EQ(g_engine.Init(*blob, opt), Status::kOk);
  MakeScene(&g_scene, 10, {101, 102});
  ExpectOkStep(&g_engine, g_scene, &g_result);
  MakeScene(&g_scene, 20, {101, 102});  // 1 s: kept
  ExpectOkStep(&g_engine, g_scene, &g_result);
  EXPECT_FALSE(g_result.rows[1].new_stream);
  MakeScene(&g_scene, 35, {101, 102});  // 1.5 s: both stale, both start afresh
  ExpectOkStep(&g_engine, g_scene, &g_result);
  EXPECT_TRUE(g_result.rows[0].new_stream);
  EXPECT_TRUE(g_result.rows[1].new_stream);
  EXPECT_FALSE(g_result.rows[0].evicted);
}

// ---------------------------------------------------------------------------
// Equality with the model when the rows stay the same

TEST(MultiAgentEngineOutput, FixedRowsEqualTheModelWithFixedStreams) {
  REQUIRE_MA_BLOB();
  using ModelCfg = Engine::ModelCfg;
  static sharp::MultiAgentModel<ModelCfg> model;
  static sharp::scene::PreparedScene prepared;
  static sharp::scene::PreprocessScratch scratch;
  static sharp::ModelInput<ModelCfg> in[3];
  static sharp::scene::PreprocessInfo<ModelCfg> info[3];
  static sharp::MultiAgentOutput<ModelCfg> out;
  ASSERT_EQ(model.Init(*blob), Status::kOk);
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  const std::vector<int64_t> rows = {101, 107, 104};
  const int streams[3] = {0, 1, 2};
  for (int end : {10, 20, 30, 50}) {
    SCOPED_TRACE(end);
    MakeScene(&g_scene, end, rows);
    ExpectOkStep(&g_engine, g_scene, &g_result);
    ASSERT_EQ(sharp::scene::PrepareScene(g_scene, prepared), Status::kOk);
    const sharp::ModelInput<ModelCfg>* ptrs[3];
    for (int r = 0; r < 3; ++r) {
      ASSERT_EQ(sharp::scene::PreprocessTarget(prepared, rows[r], scratch, in[r], info[r]), Status::kOk);
      ptrs[r] = &in[r];
    }
    ASSERT_EQ(model.Step(streams, ptrs, 3, &out), Status::kOk);
    for (int r = 0; r < 3; ++r) {
      EXPECT_EQ(g_result.rows[r].new_stream, end == 10);
      EXPECT_EQ(std::memcmp(g_engine.slot_state(g_engine.FindSlot(rows[r])), model.stream_state(r),
                            sizeof(Engine::State)),
                0)
          << "row " << r << " memory";
      double traj[kK][kTf][2];
      sharp::engine::FocalToWorld(&out.y_hat[r][0][0][0], kK * kTf, in[r].origin, in[r].theta, &traj[0][0][0]);
      EXPECT_EQ(std::memcmp(traj, g_result.rows[r].trajectories, sizeof traj), 0);
      EXPECT_EQ(std::memcmp(out.probability[r], g_result.rows[r].probabilities, sizeof(float) * kK), 0);
      for (int k = 0; k < kK; ++k) {
        double w[kTf][2];
        sharp::engine::FocalToWorld(&out.world_y_hat[k][r][0][0], kTf, in[r].origin, in[r].theta, &w[0][0]);
        EXPECT_EQ(std::memcmp(w, g_result.worlds[k].trajectories[r], sizeof w), 0) << "world " << k;
      }
    }
    for (int k = 0; k < kK; ++k) {
      EXPECT_EQ(g_result.worlds[k].logit, out.world_pi[k]);
      EXPECT_EQ(g_result.worlds[k].probability, out.world_probability[k]);
    }
  }
}

// ---------------------------------------------------------------------------
// Heap and determinism

// A sequence with joins, leaves, an eviction, a refusal and a gap; appends
// every result's bytes when `bytes` is given; returns the heap allocations
// made inside Step.
uint64_t RunSequence(Engine* e, Result* r, std::vector<uint8_t>* bytes) {
  struct StepSpec {
    int end;
    std::vector<int64_t> rows;
  };
  const StepSpec steps[] = {
      {10, {101, 102}},          {20, {101, 102, 103}},     {30, {101, 103, 105}},  {40, {101, 999}},
      {40, {101, 103, 105, 107}}, {50, {104, 101, 0, 108}}, {70, {101, 102, 103}},  {80, {101, 102, 103}},
  };
  uint64_t allocations = 0;
  for (const StepSpec& s : steps) {
    MakeScene(&g_scene, s.end, s.rows);
    sharp::testing::AllocationCounter counter;
    e->Step(g_scene, r);
    allocations += counter.count();
    if (bytes != nullptr) AppendResult(*r, bytes);
  }
  return allocations;
}

TEST(MultiAgentEngineHeap, NoAllocationDuringSteps) {
  REQUIRE_MA_BLOB();
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  EXPECT_EQ(RunSequence(&g_engine, &g_result, nullptr), 0u);
}

TEST(MultiAgentEngineDeterminism, OneAndTwoThreadsAndTwoEnginesSameBits) {
  REQUIRE_MA_BLOB();
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  ASSERT_EQ(g_engine2.Init(*blob), Status::kOk);
  sharp::platform::WorkerPool pool;
  ASSERT_TRUE(pool.Init(2));
  sharp::TaskRunnerFor<sharp::platform::WorkerPool> runner(&pool);
  ASSERT_EQ(g_engine2.SetTaskRunner(&runner), Status::kOk);
  std::vector<uint8_t> a, b;
  RunSequence(&g_engine, &g_result, &a);
  RunSequence(&g_engine2, &g_result2, &b);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size()), 0) << "1 vs 2 threads";
  const std::vector<uint8_t> sa = EngineBytes(g_engine), sb = EngineBytes(g_engine2);
  EXPECT_EQ(std::memcmp(sa.data(), sb.data(), sa.size()), 0);
  // Init forgets everything: the same engine replays the same bits.
  ASSERT_EQ(g_engine2.SetTaskRunner(nullptr), Status::kOk);
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  std::vector<uint8_t> c;
  RunSequence(&g_engine, &g_result, &c);
  EXPECT_EQ(a, c);
}

// The engine core's marks: one kWorldStep around the whole step, one
// kPrepareScene, one model step per row and the consistency module, nested
// like brackets; a hook changes no result.
struct MaMarks {
  std::vector<sharp::TimingMark> marks;
  static void Mark(void* ctx, const sharp::TimingMark& m) { static_cast<MaMarks*>(ctx)->marks.push_back(m); }
};

TEST(MultiAgentEngineTiming, MarksTheStepItsRowsAndTheConsistencyModule) {
  REQUIRE_MA_BLOB();
  MakeScene(&g_scene, 10, {101, 102, 103});
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  std::vector<uint8_t> off, on;
  AppendResult(g_result, &off);
  MaMarks rec;
  rec.marks.reserve(256);
  sharp::TimingHook hook;
  hook.mark = &MaMarks::Mark;
  hook.ctx = &rec;
  ASSERT_EQ(g_engine.Init(*blob), Status::kOk);
  g_engine.SetTimingHook(hook);
  ASSERT_EQ(g_engine.Step(g_scene, &g_result), Status::kOk);
  g_engine.SetTimingHook(sharp::TimingHook());
  AppendResult(g_result, &on);
  EXPECT_EQ(on, off);

  const std::vector<sharp::TimingMark>& m = rec.marks;
  ASSERT_GE(m.size(), 2u);
  EXPECT_EQ(m.front().block, sharp::TimedBlock::kWorldStep);
  EXPECT_FALSE(m.front().end);
  EXPECT_EQ(m.back().block, sharp::TimedBlock::kWorldStep);
  EXPECT_TRUE(m.back().end);
  std::vector<sharp::TimedBlock> open;
  int prepare = 0, model_steps = 0, consistency = 0;
  for (const sharp::TimingMark& k : m) {
    if (!k.end) {
      open.push_back(k.block);
      continue;
    }
    ASSERT_FALSE(open.empty());
    EXPECT_EQ(open.back(), k.block) << sharp::TimedBlockName(k.block);
    open.pop_back();
    prepare += k.block == sharp::TimedBlock::kPrepareScene;
    model_steps += k.block == sharp::TimedBlock::kModelStep;
    consistency += k.block == sharp::TimedBlock::kConsistencyModule;
  }
  EXPECT_TRUE(open.empty());
  EXPECT_EQ(prepare, 1);
  EXPECT_EQ(model_steps, 3);
  EXPECT_EQ(consistency, 1);
}

}  // namespace
