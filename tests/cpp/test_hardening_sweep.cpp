// No non-finite output under kOk, ever: a magnitude sweep over
// every input field of the world-frame scene, for the single-agent
// WorldEngine and the MultiAgentWorldEngine.
//
// Fields: positions (current and oldest frame), headings (current and
// oldest), velocities (current and oldest), of a target (track 101) and of a
// non-target (103); a lane point (x, y); time_s. Values: +-1e3, 1e6, 1e12,
// 1e30, float max, 1e39 (beyond float32), +-inf, nan. A target-step costs a few ms
// (the decoder's fixed work), so the SA sweep predicts one target and the MA
// sweep two rows (about 2.5 s and 4.5 s in Release) (other targets' containment: test_hardening_containment.cpp). Each value is tried as the first step of a fresh engine and as
// a streaming step (the engine holds memory), and each bad step is followed
// by a normal step. Asserted for every step:
//   * the rule: the step is refused (an error status, no rows / NaN rows), or
//     it is kOk and every kOk row is finite in every field (trajectories,
//     probabilities, frame, the others' trajectories; MA: the worlds);
//   * the outcome the plausibility limits define (scene_input.h), as a label
//     in a table printed to the test log (field x magnitude -> outcome);
//   * the following normal step is kOk and finite for every target, with no
//     track dropped; when streaming, every target continues its stream (the
//     bad step did not brick or reset it).
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "support/fixture_blobs.h"
#include "support/hardening_world.h"

namespace {

using sharp::Status;
using sharp::scene::SceneInput;
using namespace sharp::testing::hardening;

using SaCfg = sharp::Av2EngineConfig<16, 32, true, 4>;
using SaEngine = sharp::engine::WorldEngine<SaCfg>;
using SaResult = sharp::engine::WorldStepResult<SaCfg, 4>;
using MaCfg = sharp::Av2MaEngineConfig<16, 32, 4, true, 5>;
using MaEngine = sharp::engine::MultiAgentWorldEngine<MaCfg>;
using MaResult = sharp::engine::MultiAgentStepResult<MaCfg>;

SaEngine g_sa;
MaEngine g_ma;
SceneInput g_scene;
SaResult g_sa_result;
MaResult g_ma_result;

constexpr int kWindowEnd = 30;  // the geometry of every step (time_s is set separately)
constexpr int64_t kTarget = 101, kOther = 103;
const std::vector<int64_t> kSaTargets = {101};       // the SA sweep predicts the swept target
const std::vector<int64_t> kMaRows = {101, 102};      // the MA sweep: two rows, 101 the reference

enum class Kind { kPosition, kVelocity, kHeadingNow, kHeadingOld, kLane, kTime };

struct Field {
  std::string name;
  Kind kind;
  int64_t track;  // kTarget, kOther, or 0 (lane, time)
  std::function<void(SceneInput*, double)> set;
};

std::vector<Field> Fields() {
  constexpr int kNow = sharp::scene::kHistoryFrames - 1;
  std::vector<Field> f;
  for (int64_t id : {kTarget, kOther}) {
    const std::string who = id == kTarget ? "target " : "other  ";
    auto tr = [id](SceneInput* s) { return FindTrack(s, id); };
    f.push_back({who + "x now", Kind::kPosition, id, [tr](SceneInput* s, double v) { tr(s)->frames[kNow].x = v; }});
    f.push_back({who + "y oldest", Kind::kPosition, id, [tr](SceneInput* s, double v) { tr(s)->frames[0].y = v; }});
    f.push_back({who + "heading now", Kind::kHeadingNow, id,
                 [tr](SceneInput* s, double v) { tr(s)->frames[kNow].heading = v; }});
    f.push_back({who + "heading oldest", Kind::kHeadingOld, id,
                 [tr](SceneInput* s, double v) { tr(s)->frames[0].heading = v; }});
    f.push_back({who + "vx now", Kind::kVelocity, id, [tr](SceneInput* s, double v) { tr(s)->frames[kNow].vx = v; }});
    f.push_back({who + "vy oldest", Kind::kVelocity, id, [tr](SceneInput* s, double v) { tr(s)->frames[0].vy = v; }});
  }
  f.push_back({"lane point x", Kind::kLane, 0, [](SceneInput* s, double v) { s->lanes[7].centerline[13][0] = v; }});
  f.push_back({"lane point y", Kind::kLane, 0, [](SceneInput* s, double v) { s->lanes[20].centerline[0][1] = v; }});
  f.push_back({"time_s", Kind::kTime, 0, [](SceneInput* s, double v) { s->time_s = v; }});
  return f;
}

struct Magnitude {
  const char* label;
  double value;
};
const Magnitude kMagnitudes[] = {
    {"1e3", 1e3},   {"1e6", 1e6},
    {"1e12", 1e12}, {"1e30", 1e30},
    {"fltmax", static_cast<double>(FLT_MAX)},  // 3.4e38
    {"1e39", 1e39},                            // beyond float32
    {"inf", std::numeric_limits<double>::infinity()},
    {"nan", std::numeric_limits<double>::quiet_NaN()},
};

std::string Label(Status s) {
  static const std::map<Status, std::string> names = {
      {Status::kOk, "ok"},
      {Status::kSceneBadTrack, "bad-track"},
      {Status::kSceneHeadingOutOfRange, "heading"},
      {Status::kSceneTimeOutOfRange, "time-range"},
      {Status::kSceneLaneOutOfRange, "lane-range"},
      {Status::kSceneNonFinite, "non-finite"},
      {Status::kEngineClockJump, "clock-jump"},
      {Status::kStepTimestampNotIncreasing, "not-incr"},
      {Status::kStepNonFiniteOutput, "nonfin-out"},
  };
  const auto it = names.find(s);
  return it != names.end() ? it->second : Short(s);
}

// The outcome the limits of scene_input.h define for `v` in field f (every
// magnitude swept is >= 1e3, far outside a plausible position change, speed
// or target heading).
std::string Expected(const Field& f, double v, bool streaming) {
  const double a = std::fabs(v);
  const bool is_float = a <= static_cast<double>(FLT_MAX);  // false for inf, nan, 1e39
  const bool target = f.track == kTarget;
  const std::string bad = target ? "bad-track" : "dropped";
  switch (f.kind) {
    case Kind::kPosition:
    case Kind::kVelocity:
      return bad;
    case Kind::kHeadingNow:
      if (!is_float) return bad;
      return target ? "heading" : "ok";  // |theta| >= 125 rad: the target's frame is undefined
    case Kind::kHeadingOld:
      return is_float ? "ok" : bad;
    case Kind::kLane:
      if (!is_float) return "non-finite";
      return a > sharp::scene::kMaxWorldCoordinateM ? "lane-range" : "ok";
    case Kind::kTime:
      if (!is_float) return "non-finite";
      if (a > sharp::scene::kMaxTimeS) return "time-range";
      if (!streaming) return "ok";
      return v > 0 ? "clock-jump" : "not-incr";
  }
  return "?";
}

// ---------------------------------------------------------------- single agent

// The finite-or-error rule for one SA step; returns its label.
std::string CheckSa(Status s, const SaResult& r, const std::string& where) {
  EXPECT_EQ(s, r.status) << where;
  if (s != Status::kOk) {
    EXPECT_EQ(r.num_targets, 0) << where;
    return Label(s);
  }
  EXPECT_EQ(r.num_targets, static_cast<int>(kSaTargets.size())) << where;
  std::string label = "ok";
  for (int t = 0; t < r.num_targets; ++t) {
    const auto& row = r.targets[t];
    if (row.status != Status::kOk) {
      EXPECT_TRUE(std::isnan(row.trajectories[0][0][0])) << where;
      EXPECT_EQ(row.num_others, 0) << where;
      if (label == "ok") label = Label(row.status);
      EXPECT_EQ(row.track_id, kTarget) << where << ": only the swept target may fail";
      continue;
    }
    EXPECT_TRUE(AllFinite(&row.trajectories[0][0][0], sizeof row.trajectories / sizeof(double))) << where;
    EXPECT_TRUE(AllFinite(row.probabilities, SaEngine::kK)) << where;
    EXPECT_TRUE(AllFinite(row.origin, 2) && std::isfinite(row.theta)) << where;
    EXPECT_TRUE(AllFinite(&row.others[0][0][0], static_cast<size_t>(row.num_others) * SaEngine::kTf * 2)) << where;
  }
  if (label == "ok" && r.num_dropped > 0) {
    label = "dropped";
    EXPECT_EQ(r.num_dropped, 1) << where;
    EXPECT_EQ(r.dropped_track_ids[0], kOther) << where;
    for (int t = 0; t < r.num_targets; ++t) {
      for (int j = 0; j < r.targets[t].num_others; ++j) EXPECT_NE(r.targets[t].other_track_ids[j], kOther) << where;
    }
  }
  return label;
}

// The normal step after a bad one: every target kOk and finite, nothing dropped.
void NormalSa(bool streaming, const std::string& where) {
  MakeWorld(&g_scene, kWindowEnd, kSaTargets);
  g_scene.time_s = g_sa.has_previous_step() ? g_sa.previous_time_s() + 1.0 : 1.0;
  const Status s = g_sa.Step(g_scene, &g_sa_result);
  ASSERT_EQ(s, Status::kOk) << where;
  ASSERT_EQ(CheckSa(s, g_sa_result, where), "ok") << where;
  for (int t = 0; t < g_sa_result.num_targets; ++t) {
    EXPECT_EQ(g_sa_result.targets[t].status, Status::kOk) << where;
    if (streaming) EXPECT_FALSE(g_sa_result.targets[t].new_stream) << where << ": the stream was reset";
  }
}

// One table: rows field (+/-), columns magnitude.
struct Table {
  std::vector<std::string> rows;
  std::vector<std::vector<std::string>> cells;
  void Print(const char* title) const {
    std::printf("\n%s\n%-22s", title, "field");
    for (const Magnitude& m : kMagnitudes) std::printf(" %-10s", m.label);
    std::printf("\n");
    for (size_t i = 0; i < rows.size(); ++i) {
      std::printf("%-22s", rows[i].c_str());
      for (const std::string& c : cells[i]) std::printf(" %-10s", c.c_str());
      std::printf("\n");
    }
    std::fflush(stdout);
  }
};

template <class StepFn>
Table Sweep(bool streaming, StepFn&& bad_then_normal) {
  Table table;
  for (const Field& f : Fields()) {
    for (double sign : {1.0, -1.0}) {
      table.rows.push_back(f.name + (sign > 0 ? " +" : " -"));
      table.cells.emplace_back();
      for (const Magnitude& m : kMagnitudes) {
        const double v = sign * m.value;
        const std::string where = std::string(streaming ? "streaming " : "first ") + f.name + " = " +
                                  (sign > 0 ? "+" : "-") + m.label;
        const std::string got = bad_then_normal(f, v, where);
        EXPECT_EQ(got, Expected(f, v, streaming)) << where;
        table.cells.back().push_back(got);
      }
    }
  }
  return table;
}

TEST(HardeningSweep, WorldEngineEveryFieldEveryMagnitude) {
  const sharp::WeightBlob* blob = sharp::testing::BiasedFixtureBlob();
  SHARP_REQUIRE_FIXTURE_BLOB(blob);
  sharp::model::WeightPanels panels;  // packed panels from the companion file: cheaper steps, same bits
  panels.companion = sharp::testing::BiasedFixturePack();
  ASSERT_NE(panels.companion, nullptr);
  ASSERT_EQ(g_sa.Init(*blob, panels), Status::kOk);
  for (bool streaming : {false, true}) {
    g_sa.Reset();
    NormalSa(false, "warm-up");  // a first step
    if (streaming) {
      NormalSa(false, "warm-up");
    } else {
      g_sa.Reset();
    }
    const Table table = Sweep(streaming, [streaming](const Field& f, double v, const std::string& where) {
      if (!streaming) g_sa.Reset();
      MakeWorld(&g_scene, kWindowEnd, kSaTargets);
      g_scene.time_s = g_sa.has_previous_step() ? g_sa.previous_time_s() + 1.0 : 3.0;
      f.set(&g_scene, v);
      const Status s = g_sa.Step(g_scene, &g_sa_result);
      const std::string label = CheckSa(s, g_sa_result, where);
      // A refused first step leaves the engine as fresh as Reset (the
      // byte-compare tests of test_world_engine.cpp): its next step is the
      // warm-up's first step, already checked; every other case steps on.
      if (streaming || g_sa.has_previous_step()) NormalSa(streaming, where + ", next normal step");
      return label;
    });
    table.Print(streaming ? "WorldEngine, streaming step (target 101; 103 = other):"
                          : "WorldEngine, first step (target 101; 103 = other):");
  }
}

// ---------------------------------------------------------------- multi agent

std::string CheckMa(Status s, const MaResult& r, const std::string& where) {
  EXPECT_EQ(s, r.status) << where;
  if (s != Status::kOk) {
    for (int i = 0; i < r.num_rows; ++i) EXPECT_TRUE(std::isnan(r.rows[i].trajectories[0][0][0])) << where;
    for (int k = 0; k < MaEngine::kK; ++k) EXPECT_TRUE(std::isnan(r.worlds[k].probability)) << where;
    if (r.bad_row >= 0) EXPECT_EQ(r.rows[r.bad_row].track_id, kTarget) << where << ": only the swept row may fail";
    return Label(s);
  }
  EXPECT_EQ(r.num_rows, static_cast<int>(kMaRows.size())) << where;
  for (int i = 0; i < r.num_rows; ++i) {
    const auto& row = r.rows[i];
    EXPECT_EQ(row.status, Status::kOk) << where;
    EXPECT_TRUE(AllFinite(&row.trajectories[0][0][0], sizeof row.trajectories / sizeof(double))) << where;
    EXPECT_TRUE(AllFinite(row.probabilities, MaEngine::kK)) << where;
    EXPECT_TRUE(AllFinite(row.origin, 2) && std::isfinite(row.theta)) << where;
  }
  for (int k = 0; k < MaEngine::kK; ++k) {
    EXPECT_TRUE(std::isfinite(r.worlds[k].probability) && std::isfinite(r.worlds[k].logit)) << where;
    EXPECT_TRUE(AllFinite(&r.worlds[k].trajectories[0][0][0], static_cast<size_t>(r.num_rows) * MaEngine::kTf * 2))
        << where;
  }
  if (r.num_dropped > 0) {
    EXPECT_EQ(r.num_dropped, 1) << where;
    EXPECT_EQ(r.dropped_track_ids[0], kOther) << where;
    return "dropped";
  }
  return "ok";
}

void NormalMa(bool streaming, const std::string& where) {
  MakeWorld(&g_scene, kWindowEnd, kMaRows);
  g_scene.time_s = g_ma.has_previous_step() ? g_ma.previous_time_s() + 1.0 : 1.0;
  const Status s = g_ma.Step(g_scene, &g_ma_result);
  ASSERT_EQ(s, Status::kOk) << where;
  ASSERT_EQ(CheckMa(s, g_ma_result, where), "ok") << where;
  if (streaming) {
    for (int i = 0; i < g_ma_result.num_rows; ++i) EXPECT_FALSE(g_ma_result.rows[i].new_stream) << where;
  }
}

TEST(HardeningSweep, MultiAgentEngineEveryFieldEveryMagnitude) {
  const sharp::WeightBlob* blob = MaFixtureBlob(MaCfg::kModel);
  if (blob == nullptr) GTEST_SKIP() << "SHARP_TESTDATA/rt_ma_seed4.bin not available";
  ASSERT_EQ(g_ma.Init(*blob), Status::kOk);
  for (bool streaming : {false, true}) {
    g_ma.Reset();
    NormalMa(false, "warm-up");  // a first step
    if (streaming) {
      NormalMa(false, "warm-up");
    } else {
      g_ma.Reset();
    }
    const Table table = Sweep(streaming, [streaming](const Field& f, double v, const std::string& where) {
      if (!streaming) g_ma.Reset();
      MakeWorld(&g_scene, kWindowEnd, kMaRows);
      g_scene.time_s = g_ma.has_previous_step() ? g_ma.previous_time_s() + 1.0 : 3.0;
      f.set(&g_scene, v);
      const Status s = g_ma.Step(g_scene, &g_ma_result);
      const std::string label = CheckMa(s, g_ma_result, where);
      if (streaming || g_ma.has_previous_step()) NormalMa(streaming, where + ", next normal step");
      return label;
    });
    table.Print(streaming ? "MultiAgentWorldEngine, streaming step (rows 101, 102; 103 = context):"
                          : "MultiAgentWorldEngine, first step (rows 101, 102; 103 = context):");
  }
}

}  // namespace
