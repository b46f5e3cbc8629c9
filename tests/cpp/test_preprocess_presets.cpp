// AV1 and nuScenes preprocessing (sharp/scene/preprocess_av1.h,
// preprocess_nuscenes.h) against the official code.
//
// Goldens: tests/data/{av1,nuscenes}_preprocess_golden/ (README there), made by
// codegen/tools/make_official_preset_preprocess_goldens.py: the official
// Av1Extractor + Av1Dataset (split points 5, 10, 15, 20) on synthetic CSV logs,
// and the official processAgentData + NusDataset (windows ending at samples
// 1..4) on synthetic extractor records. The test builds each case's
// world-frame SceneInput from the stored raw world (float64) in
// kOfficialReplay mode and compares: counts, masks, ids, types exactly; every
// float bit for bit except the documented atan2 tail (lane angles, AV1 agent
// headings: at most 1 ulp). Also: kCausal equals the official values where
// the documentation says so, getCatId, truncation to a small capacity, the
// input statuses, no allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>

#include "common/scenario_file.h"
#include "sharp/engine/preset_scene.h"
#include "sharp/model/model_io.h"
#include "sharp/scene/preprocess_av1.h"
#include "sharp/scene/preprocess_nuscenes.h"
#include "sharp/status.h"
#include "support/alloc_counter.h"
#include "support/npy_lite.h"

namespace {

using sharp::ModelInput;
using sharp::Status;
using sharp::StatusName;
using sharp::scene::PreprocessInfo;
using sharp::scene::QuirkMode;
using sharp::testing::NpyArray;
namespace av1 = sharp::scene::av1;
namespace nus = sharp::scene::nuscenes;

// Model-input shapes of the presets (what ModelInput<Cfg> reads from a
// configuration); capacities large enough for every golden case.
template <int T, int P, int MaxAgents, int MaxLanes, int AngleSteps>
struct PresetShape {
  static constexpr int kHistorySteps = T;
  static constexpr int kAngleSteps = AngleSteps;  // the official x_angles' last axis
  static constexpr int kLanePoints = P;
  static constexpr int kMaxAgents = MaxAgents;
  static constexpr int kMaxLanes = MaxLanes;
};
using Av1Shape = PresetShape<av1::kHistoryFrames, av1::kLanePoints, 64, 128, 20>;
using NusShape = PresetShape<nus::kHistoryFrames, nus::kLanePoints, 64, 128, 14>;

std::string DataDir(const char* name) { return std::string(SHARP_SOURCE_DIR) + "/tests/data/" + name; }

struct Goldens {
  std::map<std::string, NpyArray> a;
  int cases = 0;
  std::vector<int64_t> agent_offset, lane_offset, world_track_offset, world_lane_offset;
  bool Load(const std::string& path, std::string* why) {
    if (!sharp::testing::ReadNpz(path, &a, why)) return false;
    cases = static_cast<int>(a["case_step"].size());
    int64_t ao = 0, lo = 0;
    for (int c = 0; c < cases; ++c) {
      agent_offset.push_back(ao);
      lane_offset.push_back(lo);
      ao += num_agents(c);
      lo += num_lanes(c);
    }
    int64_t to = 0, wl = 0;
    for (int64_t w = 0; w < a["world_num_tracks"].size(); ++w) {
      world_track_offset.push_back(to);
      world_lane_offset.push_back(wl);
      to += a["world_num_tracks"].Data<int32_t>()[w];
      wl += a["world_num_lanes"].Data<int32_t>()[w];
    }
    return true;
  }
  int i32(const char* k, int i) const { return a.at(k).Data<int32_t>()[i]; }
  int step(int c) const { return i32("case_step", c); }
  int world(int c) const { return i32("case_world", c); }
  int num_agents(int c) const { return i32("num_agents", c); }
  int num_lanes(int c) const { return i32("num_lanes", c); }
  int world_tracks(int w) const { return i32("world_num_tracks", w); }
  int world_lanes(int w) const { return i32("world_num_lanes", w); }
  template <class T>
  const T* agent(const char* key, int c, int per_row) const {
    return a.at(key).Data<T>() + agent_offset[static_cast<size_t>(c)] * per_row;
  }
  template <class T>
  const T* lane(const char* key, int c, int per_row) const {
    return a.at(key).Data<T>() + lane_offset[static_cast<size_t>(c)] * per_row;
  }
  // Raw world value of track row `i` of world `w` at log frame `t`.
  template <class T>
  const T* track(const char* key, int w, int i, int frames, int per_frame, int t) const {
    return a.at(key).Data<T>() + ((world_track_offset[static_cast<size_t>(w)] + i) * frames + t) * per_frame;
  }
  const double* lane_points(int w, int l, int points) const {
    return a.at("world_lanes").Data<double>() + (world_lane_offset[static_cast<size_t>(w)] + l) * points * 2;
  }
};

// Bit-for-bit comparison with a per-field count of differences.
struct Report {
  struct Field {
    int64_t values = 0, not_identical = 0, beyond_1ulp = 0;  // ulp of the expected value
    double max_abs = 0.0;
  };
  std::map<std::string, Field> f;
  void Add(const char* name, float got, float want) {
    Field& d = f[name];
    ++d.values;
    if (got == want && std::signbit(got) == std::signbit(want)) return;
    ++d.not_identical;
    d.max_abs = std::max(d.max_abs, std::fabs(static_cast<double>(got) - want));
    if (std::nextafter(want, got) != got) ++d.beyond_1ulp;
  }
  void Print(const char* title, int cases) const {
    std::printf("[ preprocessing parity: %s, %d cases ]\n", title, cases);
    for (const auto& [k, d] : f) {
      std::printf("  %-18s %7lld values  %4lld not bit-identical (%lld > 1 ulp)  max |dev| %.3g\n", k.c_str(),
                  static_cast<long long>(d.values), static_cast<long long>(d.not_identical),
                  static_cast<long long>(d.beyond_1ulp), d.max_abs);
    }
  }
  // Everything bit-exact but the atan2 tail fields, which are within 1 ulp.
  void Check(std::initializer_list<const char*> tail_fields) const {
    for (const auto& [k, d] : f) {
      bool tail = false;
      for (const char* t : tail_fields) tail = tail || k == t;
      if (tail) {
        // 1 ulp of atan2; after the (a + pi) mod 2pi - pi wrap that is at most
        // 1 ulp of the wrapped sum: <= 4.8e-7 rad.
        EXPECT_LE(d.max_abs, 4.8e-7) << k;
      } else {
        EXPECT_EQ(d.not_identical, 0) << k;
      }
    }
  }
};

// Compares one case; x_angles of the golden hold `golden_angles` entries per
// agent, of which the model reads the last (T_h - 1 in ModelInput).
template <class Cfg>
void CompareCase(const Goldens& g, int c, const ModelInput<Cfg>& in, int golden_angles, bool angle_last_only,
                 Report* rep) {
  constexpr int T = Cfg::kHistorySteps, P = Cfg::kLanePoints;
  const int n = g.num_agents(c), m = g.num_lanes(c);
  SCOPED_TRACE("world " + std::to_string(g.world(c)) + " step " + std::to_string(g.step(c)));
  ASSERT_EQ(in.num_agents, n);
  ASSERT_EQ(in.num_lanes, m);
  for (int r = 0; r < n; ++r) {
    SCOPED_TRACE("agent row " + std::to_string(r));
    ASSERT_EQ(in.agent_ids[r], g.agent<int64_t>("agent_ids", c, 1)[r]);
    EXPECT_EQ(in.x_type[r], g.agent<int32_t>("x_type", c, 1)[r]);
    EXPECT_EQ(in.x_key_valid_mask[r], g.agent<bool>("x_key_valid_mask", c, 1)[r]);
    for (int t = 0; t < T; ++t) {
      EXPECT_EQ(in.x_valid_mask[r][t], g.agent<bool>("x_valid_mask", c, T)[r * T + t]);
      rep->Add("x_positions_diff", in.x_positions_diff[r][t][0], g.agent<float>("x_positions_diff", c, 2 * T)[r * 2 * T + 2 * t]);
      rep->Add("x_positions_diff", in.x_positions_diff[r][t][1], g.agent<float>("x_positions_diff", c, 2 * T)[r * 2 * T + 2 * t + 1]);
    }
    rep->Add("x_centers", in.x_centers[r][0], g.agent<float>("x_centers", c, 2)[2 * r]);
    rep->Add("x_centers", in.x_centers[r][1], g.agent<float>("x_centers", c, 2)[2 * r + 1]);
    // ModelInput holds A = kAngleSteps entries (the official length where
    // the configuration has it, else T): the last is the one the model reads.
    constexpr int A = sizeof in.x_angles[0] / sizeof in.x_angles[0][0];
    const float* ga = g.agent<float>("x_angles", c, golden_angles) + r * golden_angles;
    rep->Add("x_angles[-1]", in.x_angles[r][A - 1], ga[golden_angles - 1]);
    if (!angle_last_only) {
      for (int t = 0; t < std::min(T, A - 1); ++t) rep->Add("x_angles[window]", in.x_angles[r][t], ga[t]);
    }
  }
  for (int r = 0; r < m; ++r) {
    SCOPED_TRACE("lane row " + std::to_string(r));
    EXPECT_EQ(in.lane_key_valid_mask[r], g.lane<bool>("lane_key_valid_mask", c, 1)[r]);
    for (int p = 0; p < P; ++p) {
      EXPECT_EQ(in.lane_valid_mask[r][p], g.lane<bool>("lane_valid_mask", c, P)[r * P + p]);
      rep->Add("lane_positions", in.lane_positions[r][p][0], g.lane<float>("lane_positions", c, 2 * P)[r * 2 * P + 2 * p]);
      rep->Add("lane_positions", in.lane_positions[r][p][1], g.lane<float>("lane_positions", c, 2 * P)[r * 2 * P + 2 * p + 1]);
    }
    // Ids are compared exactly (nuScenes: the float64 official id rounded).
    EXPECT_EQ(in.lane_ids[r], static_cast<float>(g.lane<double>("lane_ids", c, 1)[r]));
    rep->Add("lane_centers", in.lane_centers[r][0], g.lane<float>("lane_centers", c, 2)[2 * r]);
    rep->Add("lane_centers", in.lane_centers[r][1], g.lane<float>("lane_centers", c, 2)[2 * r + 1]);
    rep->Add("lane_angles", in.lane_angles[r], g.lane<float>("lane_angles", c, 1)[r]);
  }
  const double* origin = g.a.at("origin").Data<double>() + 2 * c;
  EXPECT_EQ(static_cast<double>(in.origin[0]), origin[0]);
  EXPECT_EQ(static_cast<double>(in.origin[1]), origin[1]);
  rep->Add("theta", in.theta, g.a.at("theta").Data<float>()[c]);
  rep->Add("timestamp", in.timestamp, g.a.at("timestamp").Data<float>()[c]);
  for (int r = n; r < Cfg::kMaxAgents; ++r) {
    ASSERT_FALSE(in.x_key_valid_mask[r]);
    ASSERT_EQ(in.agent_ids[r], 0);
  }
  for (int r = m; r < Cfg::kMaxLanes; ++r) {
    ASSERT_FALSE(in.lane_key_valid_mask[r]);
    ASSERT_EQ(in.lane_ids[r], 0.2345f);
  }
}

// The world-frame buffers of one dataset (engine/preset_scene.h's scene
// traits: the calls WorldEngine makes).
template <class Scene, class Cfg>
struct Work {
  typename Scene::Input scene;
  typename Scene::Prepared prepared;
  typename Scene::Scratch scratch;
  ModelInput<Cfg> input;
  PreprocessInfo<Cfg> info;
  Status Prepare() { return Scene::Prepare(scene, prepared); }
  Status Preprocess(int64_t id) { return Scene::Preprocess(prepared, id, scratch, input, info); }
};
template <class Cfg>
using Av1Work = Work<sharp::engine::detail::Av1Scene, Cfg>;
template <class Cfg>
using NusWork = Work<sharp::engine::detail::NuscenesScene, Cfg>;

// The stored world's lanes and the one target (track 0) of a scene input.
template <int P, class Input>
void FillLanesAndTarget(const Goldens& g, int w, Input* s) {
  s->num_lanes = g.world_lanes(w);
  for (int l = 0; l < s->num_lanes; ++l) {
    const double* p = g.lane_points(w, l, P);
    for (int q = 0; q < P; ++q) {
      s->lanes[l].centerline[q][0] = p[2 * q];
      s->lanes[l].centerline[q][1] = p[2 * q + 1];
    }
  }
  s->num_targets = 1;
  s->target_ids[0] = 0;
}

// Every golden case in kOfficialReplay, untruncated, compared into `rep`.
template <class W, class Fill>
void CompareOfficialReplay(const Goldens& g, Fill fill, int golden_angles, W* w, Report* rep) {
  for (int c = 0; c < g.cases; ++c) {
    fill(g, g.world(c), g.step(c), QuirkMode::kOfficialReplay, &w->scene);
    ASSERT_EQ(w->Prepare(), Status::kOk);
    const Status s = w->Preprocess(0);
    ASSERT_EQ(s, Status::kOk) << StatusName(s);
    EXPECT_FALSE(w->info.truncated);
    CompareCase(g, c, w->input, golden_angles, false, rep);
    if (::testing::Test::HasFatalFailure()) return;
  }
}

// ---------------------------------------------------------------------------
// AV1

constexpr int kAv1LogFrames = 50;

void FillAv1(const Goldens& g, int w, int k, QuirkMode mode, av1::SceneInput* s) {
  s->time_s = k * 0.1;
  s->quirks = mode;
  s->num_tracks = g.world_tracks(w);
  auto point = [&](int i, int t, av1::PointFrame* p) {
    p->valid = *g.track<bool>("world_valid", w, i, kAv1LogFrames, 1, t);
    const double* xy = g.track<double>("world_xy", w, i, kAv1LogFrames, 2, t);
    p->x = p->valid ? xy[0] : NAN;  // values of unobserved frames must not be read
    p->y = p->valid ? xy[1] : NAN;
  };
  for (int i = 0; i < s->num_tracks; ++i) {
    av1::Track& tr = s->tracks[i];
    tr.id = i;  // official agent id: the extractor row
    for (int t = 0; t < av1::kHistoryFrames; ++t) point(i, k - av1::kHistoryFrames + t, &tr.frames[t]);
    point(i, 0, &tr.theta_anchor);
    point(i, 2 * k - 7, &tr.heading_frames[0]);
    point(i, 2 * k - 6, &tr.heading_frames[1]);
  }
  FillLanesAndTarget<av1::kLanePoints>(g, w, s);
}

TEST(PreprocessAv1, MatchesOfficial) {
  Goldens g;
  std::string why;
  ASSERT_TRUE(g.Load(DataDir("av1_preprocess_golden") + "/goldens.npz", &why)) << why;
  ASSERT_EQ(g.cases, 24);
  auto w = std::make_unique<Av1Work<Av1Shape>>();
  Report rep;
  CompareOfficialReplay(g, FillAv1, 20, w.get(), &rep);
  if (HasFatalFailure()) return;
  rep.Print("AV1 (official replay), synthetic logs, split points 5..20", g.cases);
  rep.Check({"lane_angles", "x_angles[-1]", "x_angles[window]"});
}

// kCausal at the first split point (the window starts at log frame 0) is the
// official preprocessing; at later split points it differs exactly in theta
// and the headings (the look-ahead quirks), so its x_angles must differ there.
TEST(PreprocessAv1, CausalEqualsOfficialAtFirstSplitPoint) {
  Goldens g;
  std::string why;
  ASSERT_TRUE(g.Load(DataDir("av1_preprocess_golden") + "/goldens.npz", &why)) << why;
  auto w = std::make_unique<Av1Work<Av1Shape>>();
  Report rep;
  int first = 0, later_theta_differs = 0, later = 0;
  for (int c = 0; c < g.cases; ++c) {
    FillAv1(g, g.world(c), g.step(c), QuirkMode::kCausal, &w->scene);
    ASSERT_EQ(av1::PrepareScene(w->scene, w->prepared), Status::kOk);
    ASSERT_EQ(av1::PreprocessTarget(w->prepared, 0, w->scratch, w->input, w->info), Status::kOk);
    if (g.step(c) == 5) {
      CompareCase(g, c, w->input, 20, false, &rep);
      ++first;
    } else {
      ++later;
      later_theta_differs += w->input.theta != g.a.at("theta").Data<float>()[c];
    }
  }
  rep.Print("AV1 causal at k = 5", first);
  rep.Check({"lane_angles", "x_angles[-1]", "x_angles[window]"});
  EXPECT_EQ(first, 6);
  EXPECT_EQ(later_theta_differs, later);  // P9 changes theta at every later split point
}

// ---------------------------------------------------------------------------
// nuScenes

constexpr int kNusLogFrames = 17;

void FillNus(const Goldens& g, int w, int k, QuirkMode mode, nus::SceneInput* s) {
  s->time_s = (k - 1) * 0.5;
  s->quirks = mode;
  s->num_tracks = g.world_tracks(w);
  for (int i = 0; i < s->num_tracks; ++i) {
    nus::Track& tr = s->tracks[i];
    tr.id = i;
    tr.category = g.a.at("world_category").Data<int32_t>()[g.world_track_offset[w] + i];
    for (int t = 0; t < nus::kHistoryFrames; ++t) {
      const int f = k - nus::kHistoryFrames + t;
      nus::TrackFrame& fr = tr.frames[t];
      fr.valid = *g.track<bool>("world_valid", w, i, kNusLogFrames, 1, f);
      const double* xy = g.track<double>("world_xy", w, i, kNusLogFrames, 2, f);
      fr.x = fr.valid ? xy[0] : NAN;
      fr.y = fr.valid ? xy[1] : NAN;
      fr.heading = fr.valid ? *g.track<double>("world_heading", w, i, kNusLogFrames, 1, f) : NAN;
    }
    // The last frame of the dataset window pos[st : k + 12] (P6).
    const int e = std::min(k + 12, kNusLogFrames) - 1;
    tr.window_end_heading.valid = *g.track<bool>("world_valid", w, i, kNusLogFrames, 1, e);
    tr.window_end_heading.heading =
        tr.window_end_heading.valid ? *g.track<double>("world_heading", w, i, kNusLogFrames, 1, e) : NAN;
  }
  FillLanesAndTarget<nus::kLanePoints>(g, w, s);
}

TEST(PreprocessNuscenes, MatchesOfficial) {
  Goldens g;
  std::string why;
  ASSERT_TRUE(g.Load(DataDir("nuscenes_preprocess_golden") + "/goldens.npz", &why)) << why;
  ASSERT_GE(g.cases, 10);
  auto w = std::make_unique<NusWork<NusShape>>();
  Report rep;
  CompareOfficialReplay(g, FillNus, 14, w.get(), &rep);
  if (HasFatalFailure()) return;
  rep.Print("nuScenes (official replay), synthetic records, windows ending at samples 1..4", g.cases);
  rep.Check({"lane_angles"});
}

// kCausal: the heading the model reads is the current frame's, i.e. the
// official x_angles[..., 1]; everything else equals the official values.
TEST(PreprocessNuscenes, CausalReadsTheCurrentHeading) {
  Goldens g;
  std::string why;
  ASSERT_TRUE(g.Load(DataDir("nuscenes_preprocess_golden") + "/goldens.npz", &why)) << why;
  auto w = std::make_unique<NusWork<NusShape>>();
  Report rep;
  int differs = 0;
  for (int c = 0; c < g.cases; ++c) {
    FillNus(g, g.world(c), g.step(c), QuirkMode::kCausal, &w->scene);
    ASSERT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kOk);
    ASSERT_EQ(nus::PreprocessTarget(w->prepared, 0, w->scratch, w->input, w->info), Status::kOk);
    // Official entries 0 and 1 are the window's own headings: compare with a
    // 2-entry view of them.
    CompareCase(g, c, w->input, 14, true, &rep);
    constexpr int A = sizeof w->input.x_angles[0] / sizeof w->input.x_angles[0][0];
    for (int r = 0; r < g.num_agents(c); ++r) {
      const float* ga = g.agent<float>("x_angles", c, 14) + r * 14;
      rep.Add("causal x_angles[-1]", w->input.x_angles[r][A - 1], ga[1]);
      rep.Add("causal x_angles[0]", w->input.x_angles[r][0], ga[0]);
      differs += w->input.x_angles[r][A - 1] != ga[13];
    }
  }
  // x_angles[-1] (the official look-ahead value) is expected to differ.
  Report::Field la = rep.f["x_angles[-1]"];
  rep.f.erase("x_angles[-1]");
  rep.Print("nuScenes causal", g.cases);
  rep.Check({"lane_angles"});
  EXPECT_GT(la.not_identical, 0);
  EXPECT_GT(differs, 0);
}

TEST(PreprocessNuscenes, CategoryIdIsGetCatId) {
  std::ifstream f(DataDir("nuscenes_preprocess_golden") + "/categories.txt");
  ASSERT_TRUE(f.good());
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    const size_t tab = line.find('\t');
    ASSERT_NE(tab, std::string::npos);
    const int want = std::stoi(line.substr(0, tab));
    const std::string name = line.substr(tab + 1);
    EXPECT_EQ(nus::CategoryId(name.c_str()), want) << "'" << name << "'";
    ++n;
  }
  EXPECT_GE(n, 30);
}

// ---------------------------------------------------------------------------
// Scenario files (docs/scenario_format.md, version 2): the window builders give
// the scene inputs whose preprocessing is the official one.

TEST(PresetScenarioFile, WindowsReproduceTheOfficialInputs) {
  std::string why;
  {
    Goldens g;
    ASSERT_TRUE(g.Load(DataDir("av1_preprocess_golden") + "/goldens.npz", &why)) << why;
    sharp::tools::Scenario sc;
    ASSERT_TRUE(sharp::tools::ReadScenarioFile(DataDir("av1_preprocess_golden") + "/world0.scenario", &sc, &why))
        << why;
    ASSERT_EQ(sc.dataset, sharp::tools::ScenarioDataset::kAv1);
    auto w = std::make_unique<Av1Work<Av1Shape>>();
    Report rep;
    int cases = 0;
    for (int c = 0; c < g.cases; ++c) {
      if (g.world(c) != 0) continue;
      ASSERT_TRUE(sharp::tools::BuildWindowAv1(sc, g.step(c), QuirkMode::kOfficialReplay, &w->scene, &why)) << why;
      w->scene.target_ids[w->scene.num_targets++] = 0;
      ASSERT_EQ(av1::PrepareScene(w->scene, w->prepared), Status::kOk);
      ASSERT_EQ(av1::PreprocessTarget(w->prepared, 0, w->scratch, w->input, w->info), Status::kOk);
      CompareCase(g, c, w->input, 20, false, &rep);
      ++cases;
    }
    EXPECT_EQ(cases, 4);
    rep.Check({"lane_angles", "x_angles[-1]", "x_angles[window]"});
    sharp::scene::SceneInput av2;
    EXPECT_FALSE(sharp::tools::BuildWindow(sc, 10, &av2, &why));  // not an AV2 file
  }
  {
    Goldens g;
    ASSERT_TRUE(g.Load(DataDir("nuscenes_preprocess_golden") + "/goldens.npz", &why)) << why;
    sharp::tools::Scenario sc;
    ASSERT_TRUE(
        sharp::tools::ReadScenarioFile(DataDir("nuscenes_preprocess_golden") + "/world0.scenario", &sc, &why))
        << why;
    ASSERT_EQ(sc.dataset, sharp::tools::ScenarioDataset::kNuscenes);
    auto w = std::make_unique<NusWork<NusShape>>();
    Report rep;
    int cases = 0;
    for (int c = 0; c < g.cases; ++c) {
      if (g.world(c) != 0) continue;
      ASSERT_TRUE(sharp::tools::BuildWindowNuscenes(sc, g.step(c), QuirkMode::kOfficialReplay, &w->scene, &why))
          << why;
      w->scene.target_ids[w->scene.num_targets++] = 0;
      ASSERT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kOk);
      ASSERT_EQ(nus::PreprocessTarget(w->prepared, 0, w->scratch, w->input, w->info), Status::kOk);
      CompareCase(g, c, w->input, 14, false, &rep);
      ++cases;
    }
    EXPECT_GE(cases, 2);
    rep.Check({"lane_angles"});
  }
}

// ---------------------------------------------------------------------------
// Capacity, statuses, no heap.

TEST(PreprocessPresets, TruncatesToASmallCapacity) {
  Goldens g;
  std::string why;
  ASSERT_TRUE(g.Load(DataDir("av1_preprocess_golden") + "/goldens.npz", &why)) << why;
  using Small = PresetShape<av1::kHistoryFrames, av1::kLanePoints, 4, 8, 20>;
  auto w = std::make_unique<Av1Work<Small>>();
  int truncated = 0;
  for (int c = 0; c < g.cases; ++c) {
    FillAv1(g, g.world(c), g.step(c), QuirkMode::kOfficialReplay, &w->scene);
    ASSERT_EQ(av1::PrepareScene(w->scene, w->prepared), Status::kOk);
    ASSERT_EQ(av1::PreprocessTarget(w->prepared, 0, w->scratch, w->input, w->info), Status::kOk);
    EXPECT_EQ(w->info.official_num_agents, g.num_agents(c));
    EXPECT_EQ(w->info.official_num_lanes, g.num_lanes(c));
    EXPECT_EQ(w->info.agents_truncated, g.num_agents(c) > 4);
    EXPECT_EQ(w->info.lanes_truncated, g.num_lanes(c) > 8);
    EXPECT_EQ(w->input.num_agents, std::min(4, g.num_agents(c)));
    truncated += w->info.truncated;
    // Kept agents are official agents, in official order, target first.
    int prev = -1;
    const int64_t* ids = g.agent<int64_t>("agent_ids", c, 1);
    for (int r = 0; r < w->input.num_agents; ++r) {
      int found = -1;
      for (int q = 0; q < g.num_agents(c); ++q) found = ids[q] == w->input.agent_ids[r] ? q : found;
      ASSERT_GT(found, prev);
      prev = found;
    }
    EXPECT_EQ(w->input.agent_ids[0], 0);
  }
  EXPECT_GT(truncated, 10);
}

TEST(PreprocessPresets, Statuses) {
  Goldens g;
  std::string why;
  ASSERT_TRUE(g.Load(DataDir("nuscenes_preprocess_golden") + "/goldens.npz", &why)) << why;
  auto w = std::make_unique<NusWork<NusShape>>();
  auto fresh = [&] { FillNus(g, 0, 5, QuirkMode::kOfficialReplay, &w->scene); };
  fresh();
  w->scene.tracks[1].category = 7;
  EXPECT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kSceneBadObjectType);
  fresh();
  w->scene.lanes[3].centerline[5][0] = w->scene.lanes[3].centerline[4][0];
  w->scene.lanes[3].centerline[5][1] = w->scene.lanes[3].centerline[4][1];
  EXPECT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kSceneDegenerateLane);
  fresh();
  w->scene.lanes[0].centerline[0][0] = NAN;
  EXPECT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kSceneNonFinite);
  fresh();
  w->scene.num_lanes = 0;
  EXPECT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kSceneNoLanes);
  fresh();
  w->scene.tracks[2].id = 1;
  EXPECT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kSceneDuplicateTrackId);
  fresh();
  w->scene.num_tracks = sharp::scene::kMaxTracks + 1;
  EXPECT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kSceneTooManyTracks);
  // A NaN in a valid frame drops the track (contained), the target still runs.
  fresh();
  int bad = -1;
  for (int i = 1; i < w->scene.num_tracks && bad < 0; ++i) bad = w->scene.tracks[i].frames[1].valid ? i : -1;
  ASSERT_GT(bad, 0);
  w->scene.tracks[bad].frames[1].x = NAN;
  ASSERT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kOk);
  EXPECT_EQ(w->prepared.num_dropped, 1);
  EXPECT_EQ(w->prepared.dropped_track_id[0], bad);
  ASSERT_EQ(nus::PreprocessTarget(w->prepared, 0, w->scratch, w->input, w->info), Status::kOk);
  for (int r = 0; r < w->input.num_agents; ++r) EXPECT_NE(w->input.agent_ids[r], bad);
  EXPECT_EQ(nus::PreprocessTarget(w->prepared, bad, w->scratch, w->input, w->info), Status::kSceneBadTrack);
  EXPECT_EQ(nus::PreprocessTarget(w->prepared, 999, w->scratch, w->input, w->info), Status::kSceneTargetNotFound);
  // A jump of more than 100 m/s * 0.5 s between the two samples drops the track.
  fresh();
  w->scene.tracks[bad].frames[0] = w->scene.tracks[bad].frames[1];
  w->scene.tracks[bad].frames[0].x -= 50.5;
  ASSERT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kOk);
  EXPECT_EQ(w->prepared.num_dropped, 1);
  // Target not observed now; far from every lane.
  fresh();
  w->scene.tracks[0].frames[1].valid = false;
  ASSERT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kOk);
  EXPECT_EQ(nus::PreprocessTarget(w->prepared, 0, w->scratch, w->input, w->info), Status::kSceneTargetNotObserved);
  fresh();
  w->scene.tracks[0].frames[0].valid = false;
  w->scene.tracks[0].frames[1].x += 5000.0;
  ASSERT_EQ(nus::PrepareScene(w->scene, w->prepared), Status::kOk);
  EXPECT_EQ(nus::PreprocessTarget(w->prepared, 0, w->scratch, w->input, w->info), Status::kSceneNoLanes);
  w->prepared.ready = false;
  EXPECT_EQ(nus::PreprocessTarget(w->prepared, 0, w->scratch, w->input, w->info), Status::kSceneNotPrepared);

  // AV1: degenerate lane (points 4 and 5), a NaN heading frame drops the track.
  Goldens g1;
  ASSERT_TRUE(g1.Load(DataDir("av1_preprocess_golden") + "/goldens.npz", &why)) << why;
  auto w1 = std::make_unique<Av1Work<Av1Shape>>();
  FillAv1(g1, 0, 10, QuirkMode::kOfficialReplay, &w1->scene);
  w1->scene.lanes[2].centerline[5][0] = w1->scene.lanes[2].centerline[4][0];
  w1->scene.lanes[2].centerline[5][1] = w1->scene.lanes[2].centerline[4][1];
  EXPECT_EQ(av1::PrepareScene(w1->scene, w1->prepared), Status::kSceneDegenerateLane);
  FillAv1(g1, 0, 10, QuirkMode::kOfficialReplay, &w1->scene);
  w1->scene.tracks[0].heading_frames[1] = {NAN, 0.0, true};
  ASSERT_EQ(av1::PrepareScene(w1->scene, w1->prepared), Status::kOk);
  EXPECT_EQ(av1::PreprocessTarget(w1->prepared, 0, w1->scratch, w1->input, w1->info), Status::kSceneBadTrack);
  FillAv1(g1, 0, 10, QuirkMode::kOfficialReplay, &w1->scene);
  w1->scene.time_s = 2.0e5;
  EXPECT_EQ(av1::PrepareScene(w1->scene, w1->prepared), Status::kSceneTimeOutOfRange);
}

TEST(PreprocessPresets, NoHeap) {
  Goldens g1, g2;
  std::string why;
  ASSERT_TRUE(g1.Load(DataDir("av1_preprocess_golden") + "/goldens.npz", &why)) << why;
  ASSERT_TRUE(g2.Load(DataDir("nuscenes_preprocess_golden") + "/goldens.npz", &why)) << why;
  auto w1 = std::make_unique<Av1Work<Av1Shape>>();
  auto w2 = std::make_unique<NusWork<NusShape>>();
  FillAv1(g1, 2, 20, QuirkMode::kOfficialReplay, &w1->scene);
  FillNus(g2, 1, 5, QuirkMode::kOfficialReplay, &w2->scene);
  sharp::testing::AllocationCounter counter;
  EXPECT_EQ(av1::PrepareScene(w1->scene, w1->prepared), Status::kOk);
  EXPECT_EQ(av1::PreprocessTarget(w1->prepared, 0, w1->scratch, w1->input, w1->info), Status::kOk);
  EXPECT_EQ(nus::PrepareScene(w2->scene, w2->prepared), Status::kOk);
  EXPECT_EQ(nus::PreprocessTarget(w2->prepared, 0, w2->scratch, w2->input, w2->info), Status::kOk);
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
