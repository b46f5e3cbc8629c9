// Preprocessing (sharp/scene/preprocess.h) against the official code.
//
// Goldens: tests/data/av2_preprocess_golden/ (README there), made by
// codegen/tools/make_official_preprocess_goldens.py from the official
// Av2Extractor + Av2Dataset.process_single_agent + collate_fn on the real AV2
// scenario (every target valid at 1, 2, 3, 4, 5 s) and on a synthetic scene
// that reaches torch.cdist's direct form. The test feeds the same float64
// scene (scene.txt) through SceneInput -> PrepareScene -> PreprocessTarget and
// compares: counts, masks, ids exactly; floats within 1e-5, and bit for bit
// except the documented lane-angle tail (1 ulp). Also: truncation to a tiny
// capacity, every input status, torch_math against torch, no allocation.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "sharp/engine_config.h"
#include "sharp/model/model_io.h"
#include "sharp/scene/preprocess.h"
#include "sharp/scene/scene_input.h"
#include "sharp/scene/torch_math.h"
#include "sharp/status.h"
#include "support/alloc_counter.h"
#include "support/npy_lite.h"

namespace {

using sharp::Av2Default;
using sharp::ModelInput;
using sharp::Status;
using sharp::StatusName;
using sharp::scene::kHistoryFrames;
using sharp::scene::kLanePoints;
using sharp::scene::ObjectType;
using sharp::scene::PreparedScene;
using sharp::scene::PrepareScene;
using sharp::scene::PreprocessInfo;
using sharp::scene::PreprocessScratch;
using sharp::scene::PreprocessTarget;
using sharp::scene::SceneInput;
using sharp::testing::NpyArray;

constexpr float kFloatTolerance = 1e-5f;

std::string GoldenDir() { return std::string(SHARP_SOURCE_DIR) + "/tests/data/av2_preprocess_golden"; }

// ---------------------------------------------------------------------------
// scene.txt (format: codegen/tools/make_official_preprocess_goldens.py, write_scene_txt)

struct TextScene {
  struct TrackData {
    int64_t id = 0;
    int type = 0;
    std::map<int, std::array<double, 5>> states;  // timestep -> x y heading vx vy
  };
  struct LaneData {
    int64_t id = 0;
    double cl[kLanePoints][2];
  };
  std::vector<TrackData> tracks;
  std::vector<LaneData> lanes;
};

bool ReadScene(const std::string& path, TextScene* sc, std::string* why) {
  std::ifstream f(path);
  if (!f) {
    *why = path + ": cannot open";
    return false;
  }
  std::string word;
  int version = 0, n = 0;
  if (!(f >> word >> version) || word != "sharp-preprocess-scene" || version != 1) {
    *why = "bad magic";
    return false;
  }
  if (!(f >> word >> n) || word != "tracks") return *why = "tracks", false;
  sc->tracks.resize(static_cast<size_t>(n));
  for (auto& t : sc->tracks) {
    int k = 0;
    if (!(f >> word >> t.id >> t.type >> k) || word != "track") return *why = "track", false;
    for (int i = 0; i < k; ++i) {
      int ts = 0;
      std::string v[5];
      if (!(f >> ts >> v[0] >> v[1] >> v[2] >> v[3] >> v[4])) return *why = "state", false;
      auto& s = t.states[ts];
      for (int j = 0; j < 5; ++j) s[static_cast<size_t>(j)] = std::strtod(v[j].c_str(), nullptr);
    }
  }
  if (!(f >> word >> n) || word != "lanes") return *why = "lanes", false;
  sc->lanes.resize(static_cast<size_t>(n));
  for (auto& l : sc->lanes) {
    if (!(f >> word >> l.id) || word != "lane") return *why = "lane", false;
    for (int p = 0; p < kLanePoints; ++p) {
      std::string x, y;
      if (!(f >> x >> y)) return *why = "lane point", false;
      l.cl[p][0] = std::strtod(x.c_str(), nullptr);
      l.cl[p][1] = std::strtod(y.c_str(), nullptr);
    }
  }
  if (!(f >> word) || word != "end") return *why = "end", false;
  return true;
}

// The window ending at frame step-1: every track with a state in it, in order.
void FillWindow(const TextScene& sc, int step, SceneInput* in) {
  in->time_s = step * 0.1;  // official: torch.Tensor([step * 0.1])
  in->num_tracks = 0;
  for (const auto& t : sc.tracks) {
    sharp::scene::Track tr;
    tr.id = t.id;
    tr.type = static_cast<ObjectType>(t.type);
    bool any = false;
    for (int k = 0; k < kHistoryFrames; ++k) {
      auto it = t.states.find(step - kHistoryFrames + k);
      sharp::scene::TrackFrame& fr = tr.frames[k];
      if (it == t.states.end()) {
        fr = sharp::scene::TrackFrame{};
        fr.x = fr.y = NAN;  // never read
        continue;
      }
      fr = {it->second[0], it->second[1], it->second[2], it->second[3], it->second[4], true};
      any = true;
    }
    if (any) in->tracks[in->num_tracks++] = tr;
  }
  in->num_lanes = static_cast<int>(sc.lanes.size());
  for (size_t l = 0; l < sc.lanes.size(); ++l) {
    in->lanes[l].id = sc.lanes[l].id;
    std::memcpy(in->lanes[l].centerline, sc.lanes[l].cl, sizeof sc.lanes[l].cl);
  }
  in->num_targets = 0;
}

// ---------------------------------------------------------------------------
// Goldens

struct Goldens {
  std::map<std::string, NpyArray> a;
  int cases = 0;
  std::vector<int64_t> agent_offset, lane_offset;

  bool Load(const std::string& path, std::string* why) {
    if (!sharp::testing::ReadNpz(path, &a, why)) return false;
    cases = static_cast<int>(a["step"].size());
    int64_t ao = 0, lo = 0;
    for (int c = 0; c < cases; ++c) {
      agent_offset.push_back(ao);
      lane_offset.push_back(lo);
      ao += num_agents(c);
      lo += num_lanes(c);
    }
    return true;
  }
  int step(int c) const { return a.at("step").Data<int32_t>()[c]; }
  int64_t target(int c) const { return a.at("target_id").Data<int64_t>()[c]; }
  int num_agents(int c) const { return a.at("num_agents").Data<int32_t>()[c]; }
  int num_lanes(int c) const { return a.at("num_lanes").Data<int32_t>()[c]; }
  template <class T>
  const T* agent(const char* key, int c, int per_row) const {
    return a.at(key).Data<T>() + agent_offset[static_cast<size_t>(c)] * per_row;
  }
  template <class T>
  const T* lane(const char* key, int c, int per_row) const {
    return a.at(key).Data<T>() + lane_offset[static_cast<size_t>(c)] * per_row;
  }
};

// Per-field float deviations over all compared cases.
struct Deviation {
  int64_t values = 0;
  int64_t not_identical = 0;  // a != b (numerically; +0 == -0)
  int64_t sign_of_zero = 0;   // equal but one is -0
  double max_abs = 0.0;
  void Add(float got, float want) {
    ++values;
    if (got != want) {
      ++not_identical;
      max_abs = std::max(max_abs, std::fabs(static_cast<double>(got) - want));
    } else if (std::signbit(got) != std::signbit(want)) {
      ++sign_of_zero;
    }
  }
};

struct Report {
  std::map<std::string, Deviation> fields;
  int cases = 0;
  int lane_angle_tail_diffs = 0;
  int outliers = 0;  // agents the outlier rule dropped, summed over the cases
  void Print(const char* title) const {
    std::printf("[ preprocessing parity: %s, %d cases, %d agents dropped by the outlier rule ]\n", title, cases,
                outliers);
    for (const auto& [k, d] : fields) {
      std::printf("  %-22s %8lld values  %5lld not bit-identical  max |dev| %.3g  (-0 vs +0: %lld)\n", k.c_str(),
                  static_cast<long long>(d.values), static_cast<long long>(d.not_identical), d.max_abs,
                  static_cast<long long>(d.sign_of_zero));
    }
  }
};

template <class Cfg>
void CompareCase(const Goldens& g, int c, const ModelInput<Cfg>& in, const PreprocessInfo<Cfg>& info,
                 int scene_lanes, Report* rep) {
  const int n = g.num_agents(c), m = g.num_lanes(c);
  SCOPED_TRACE("step " + std::to_string(g.step(c)) + " target " + std::to_string(g.target(c)));
  ASSERT_EQ(in.num_agents, n);
  ASSERT_EQ(in.num_lanes, m);
  auto fl = [&](const char* name, const float* got, const float* want, int count) {
    Deviation& d = rep->fields[name];
    for (int i = 0; i < count; ++i) {
      d.Add(got[i], want[i]);
      ASSERT_LE(std::fabs(static_cast<double>(got[i]) - want[i]), kFloatTolerance) << name << "[" << i << "]";
    }
  };
  for (int r = 0; r < n; ++r) {
    SCOPED_TRACE("agent row " + std::to_string(r));
    EXPECT_EQ(in.agent_ids[r], g.agent<int64_t>("agent_ids", c, 1)[r]);
    EXPECT_EQ(in.x_type[r], g.agent<int32_t>("x_type", c, 1)[r]);
    EXPECT_EQ(in.x_key_valid_mask[r], g.agent<bool>("x_key_valid_mask", c, 1)[r]);
    for (int t = 0; t < kHistoryFrames; ++t) {
      EXPECT_EQ(in.x_valid_mask[r][t], g.agent<bool>("x_valid_mask", c, kHistoryFrames)[r * kHistoryFrames + t]);
    }
    fl("x_positions_diff", &in.x_positions_diff[r][0][0], g.agent<float>("x_positions_diff", c, 20) + r * 20, 20);
    fl("x_velocity_diff", in.x_velocity_diff[r], g.agent<float>("x_velocity_diff", c, 10) + r * 10, 10);
    fl("x_centers", in.x_centers[r], g.agent<float>("x_centers", c, 2) + r * 2, 2);
    fl("x_angles", in.x_angles[r], g.agent<float>("x_angles", c, 10) + r * 10, 10);
  }
  for (int r = 0; r < m; ++r) {
    SCOPED_TRACE("lane row " + std::to_string(r));
    EXPECT_EQ(in.lane_key_valid_mask[r], g.lane<bool>("lane_key_valid_mask", c, 1)[r]);
    for (int p = 0; p < kLanePoints; ++p) {
      EXPECT_EQ(in.lane_valid_mask[r][p], g.lane<bool>("lane_valid_mask", c, kLanePoints)[r * kLanePoints + p]);
    }
    // lane_ids are compared exactly (they are ids): same float bits.
    EXPECT_EQ(in.lane_ids[r], g.lane<float>("lane_ids", c, 1)[r]);
    fl("lane_ids", &in.lane_ids[r], g.lane<float>("lane_ids", c, 1) + r, 1);
    fl("lane_positions", &in.lane_positions[r][0][0], g.lane<float>("lane_positions", c, 40) + r * 40, 40);
    fl("lane_centers", in.lane_centers[r], g.lane<float>("lane_centers", c, 2) + r * 2, 2);
    fl("lane_angles", &in.lane_angles[r], g.lane<float>("lane_angles", c, 1) + r, 1);
    // torch.atan2 uses SLEEF for whole blocks of 16 of all scene lanes and libm
    // atan2f for the rest; only those may differ (by 1 ulp).
    const float want = g.lane<float>("lane_angles", c, 1)[r];
    if (in.lane_angles[r] != want) {
      EXPECT_GE(info.lane_index[r], scene_lanes - scene_lanes % 16) << "lane angle differs in a SLEEF block";
      EXPECT_EQ(std::fabs(std::nextafter(want, in.lane_angles[r]) - in.lane_angles[r]), 0.0f) << "more than 1 ulp";
      ++rep->lane_angle_tail_diffs;
    }
  }
  fl("origin", in.origin, g.a.at("origin").Data<float>() + 2 * c, 2);
  fl("theta", &in.theta, g.a.at("theta").Data<float>() + c, 1);
  fl("timestamp", &in.timestamp, g.a.at("timestamp").Data<float>() + c, 1);
  // collate_fn padding past the rows in use.
  for (int r = n; r < Cfg::kMaxAgents; ++r) {
    ASSERT_FALSE(in.x_key_valid_mask[r]);
    ASSERT_EQ(in.agent_ids[r], 0);
    ASSERT_EQ(in.x_centers[r][0], 0.0f);
  }
  for (int r = m; r < Cfg::kMaxLanes; ++r) {
    ASSERT_FALSE(in.lane_key_valid_mask[r]);
    ASSERT_EQ(in.lane_ids[r], 0.2345f);
    ASSERT_EQ(in.lane_positions[r][0][0], 0.0f);
  }
  ++rep->cases;
}

// Agents of the radius rule alone (the target included): valid at the
// current frame and nearer the target than 150 m in float32, as preprocess.h
// says. The outlier rule then drops info.num_outliers of them.
int RadiusAgents(const SceneInput& s, int64_t target) {
  const sharp::scene::Track* t = nullptr;
  for (int i = 0; i < s.num_tracks; ++i) {
    if (s.tracks[i].id == target) t = &s.tracks[i];
  }
  if (t == nullptr) return 0;
  const float ox = static_cast<float>(t->frames[9].x), oy = static_cast<float>(t->frames[9].y);
  int n = 1;
  for (int i = 0; i < s.num_tracks; ++i) {
    const sharp::scene::TrackFrame& f = s.tracks[i].frames[9];
    if (&s.tracks[i] == t || !f.valid) continue;
    const float dx = static_cast<float>(f.x) - ox, dy = static_cast<float>(f.y) - oy;
    if (std::sqrt(std::fma(dy, dy, dx * dx)) < 150.0f) ++n;
  }
  return n;
}

// Big objects live here, not on the stack.
struct Work {
  SceneInput scene;
  PreparedScene prepared;
  PreprocessScratch scratch;
  ModelInput<Av2Default> input;
  PreprocessInfo<Av2Default> info;
};

void RunParity(const std::string& scene_file, const std::string& golden_file, const char* title,
               std::map<std::string, Deviation>* out = nullptr) {
  TextScene sc;
  std::string why;
  ASSERT_TRUE(ReadScene(GoldenDir() + "/" + scene_file, &sc, &why)) << why;
  Goldens g;
  ASSERT_TRUE(g.Load(GoldenDir() + "/" + golden_file, &why)) << why;
  ASSERT_GT(g.cases, 0);
  auto w = std::make_unique<Work>();
  Report rep;
  int prepared_step = -1;
  for (int c = 0; c < g.cases; ++c) {
    if (g.step(c) != prepared_step) {
      FillWindow(sc, g.step(c), &w->scene);
      for (int k = c; k < g.cases && g.step(k) == g.step(c); ++k) w->scene.target_ids[w->scene.num_targets++] = g.target(k);
      ASSERT_EQ(PrepareScene(w->scene, w->prepared), Status::kOk);
      prepared_step = g.step(c);
    }
    const Status s = PreprocessTarget(w->prepared, g.target(c), w->scratch, w->input, w->info);
    ASSERT_EQ(s, Status::kOk) << StatusName(s);
    EXPECT_FALSE(w->info.truncated);
    EXPECT_EQ(w->info.official_num_agents, g.num_agents(c));
    EXPECT_EQ(w->info.official_num_lanes, g.num_lanes(c));
    // The official count is after the outlier rule: what it dropped is the rest.
    EXPECT_EQ(w->info.num_outliers, RadiusAgents(w->scene, g.target(c)) - g.num_agents(c));
    rep.outliers += w->info.num_outliers;
    CompareCase(g, c, w->input, w->info, w->scene.num_lanes, &rep);
    if (::testing::Test::HasFatalFailure()) return;
  }
  // Where the official code fails for want of a lane, the library refuses.
  const NpyArray& nl_step = g.a.at("no_lane_step");
  for (int64_t k = 0; k < nl_step.size(); ++k) {
    const int step = nl_step.Data<int32_t>()[k];
    const int64_t id = g.a.at("no_lane_target_id").Data<int64_t>()[k];
    FillWindow(sc, step, &w->scene);
    ASSERT_EQ(PrepareScene(w->scene, w->prepared), Status::kOk);
    EXPECT_EQ(PreprocessTarget(w->prepared, id, w->scratch, w->input, w->info), Status::kSceneNoLanes)
        << "step " << step << " target " << id;
  }
  rep.Print(title);
  std::printf("  lane angles in torch's libm tail (not SLEEF), 1 ulp off: %d; official no-lane failures: %lld\n",
              rep.lane_angle_tail_diffs, static_cast<long long>(nl_step.size()));
  for (const auto& [k, d] : rep.fields) {
    // Bit-exact everywhere but the lane-angle tail (preprocess.h).
    if (k != "lane_angles") EXPECT_EQ(d.not_identical, 0) << k;
    EXPECT_EQ(d.sign_of_zero, 0) << k;
  }
  if (out) *out = rep.fields;
}

TEST(PreprocessAv2, MatchesOfficialOnRealScenario) {
  std::map<std::string, Deviation> dev;
  RunParity("scene.txt", "goldens.npz", "AV2 0a1e6f0a, steps 10..50, every valid target", &dev);
  // lane_angles: at most 1 ulp of pi.
  EXPECT_LE(dev["lane_angles"].max_abs, 2.4e-7);
}

TEST(PreprocessAv2, MatchesOfficialOnSyntheticScene) {
  RunParity("synthetic_scene.txt", "synthetic_goldens.npz", "synthetic (cdist direct form, wrap edges)");
}

// ---------------------------------------------------------------------------
// Capacity: a real case with more tokens than a tiny model holds.

using Tiny = sharp::Av2EngineConfig<4, 8>;

TEST(PreprocessAv2, TruncatesToNearestTokens) {
  TextScene sc;
  std::string why;
  ASSERT_TRUE(ReadScene(GoldenDir() + "/scene.txt", &sc, &why)) << why;
  Goldens g;
  ASSERT_TRUE(g.Load(GoldenDir() + "/goldens.npz", &why)) << why;
  auto w = std::make_unique<Work>();
  auto tiny = std::make_unique<ModelInput<Tiny>>();
  auto info = std::make_unique<PreprocessInfo<Tiny>>();
  int tested = 0;
  for (int c = 0; c < g.cases; ++c) {
    const int n = g.num_agents(c), m = g.num_lanes(c);
    ASSERT_GT(n, Tiny::kMaxAgents);
    ASSERT_GT(m, Tiny::kMaxLanes);
    FillWindow(sc, g.step(c), &w->scene);
    ASSERT_EQ(PrepareScene(w->scene, w->prepared), Status::kOk);
    ASSERT_EQ(PreprocessTarget(w->prepared, g.target(c), w->scratch, *tiny, *info), Status::kOk);
    EXPECT_TRUE(info->truncated);
    EXPECT_TRUE(info->agents_truncated);
    EXPECT_TRUE(info->lanes_truncated);
    EXPECT_EQ(info->official_num_agents, n);
    EXPECT_EQ(info->official_num_lanes, m);
    ASSERT_EQ(tiny->num_agents, Tiny::kMaxAgents);
    ASSERT_EQ(tiny->num_lanes, Tiny::kMaxLanes);

    // Agents: the target first; the others are golden rows, in golden order,
    // and none of the dropped rows is nearer than a kept one.
    const float* ctr = g.agent<float>("x_centers", c, 2);
    const int64_t* ids = g.agent<int64_t>("agent_ids", c, 1);
    std::vector<int> rows;
    for (int r = 0; r < Tiny::kMaxAgents; ++r) {
      int row = -1;
      for (int k = 0; k < n; ++k) {
        if (ids[k] == tiny->agent_ids[r]) row = k;
      }
      ASSERT_GE(row, 0);
      rows.push_back(row);
      EXPECT_EQ(std::memcmp(tiny->x_centers[r], ctr + 2 * row, 8), 0);
      EXPECT_EQ(std::memcmp(tiny->x_positions_diff[r], g.agent<float>("x_positions_diff", c, 20) + 20 * row, 80), 0);
    }
    EXPECT_EQ(rows[0], 0);
    EXPECT_TRUE(std::is_sorted(rows.begin(), rows.end()));
    auto dist = [&](int row) { return std::hypot(double(ctr[2 * row]), double(ctr[2 * row + 1])); };
    double kept_max = 0, dropped_min = INFINITY;
    for (int k = 1; k < n; ++k) {
      if (std::count(rows.begin(), rows.end(), k)) {
        kept_max = std::max(kept_max, dist(k));
      } else {
        dropped_min = std::min(dropped_min, dist(k));
      }
    }
    EXPECT_LE(kept_max, dropped_min + 1e-3);

    // Lanes: golden rows in golden order, nearest by their nearest valid point.
    const float* lid = g.lane<float>("lane_ids", c, 1);
    const float* lpos = g.lane<float>("lane_positions", c, 40);
    const bool* lval = g.lane<bool>("lane_valid_mask", c, kLanePoints);
    auto lane_dist = [&](int row) {
      double d = INFINITY;
      for (int p = 0; p < kLanePoints; ++p) {
        if (lval[row * kLanePoints + p]) d = std::min(d, std::hypot(double(lpos[row * 40 + 2 * p]), double(lpos[row * 40 + 2 * p + 1])));
      }
      return d;
    };
    std::vector<int> lrows;
    for (int r = 0; r < Tiny::kMaxLanes; ++r) {
      int row = -1;
      for (int k = 0; k < m; ++k) {
        if (std::memcmp(&lid[k], &tiny->lane_ids[r], 4) == 0 &&
            std::memcmp(lpos + 40 * k, tiny->lane_positions[r], 160) == 0) {
          row = k;
        }
      }
      ASSERT_GE(row, 0) << "lane row " << r << " is not an official lane";
      lrows.push_back(row);
    }
    EXPECT_TRUE(std::is_sorted(lrows.begin(), lrows.end()));
    double lkept_max = 0, ldropped_min = INFINITY;
    for (int k = 0; k < m; ++k) {
      if (std::count(lrows.begin(), lrows.end(), k)) {
        lkept_max = std::max(lkept_max, lane_dist(k));
      } else {
        ldropped_min = std::min(ldropped_min, lane_dist(k));
      }
    }
    EXPECT_LE(lkept_max, ldropped_min + 1e-3);
    for (int r = 0; r < Tiny::kMaxAgents; ++r) EXPECT_GE(info->agent_track_index[r], 0);
    for (int r = 0; r < Tiny::kMaxLanes; ++r) EXPECT_GE(info->lane_index[r], 0);
    ++tested;
  }
  EXPECT_EQ(tested, g.cases);
}

// Capacity with a synthetic crowd: 100 agents on a lane grid, 4 agent and 8
// lane tokens; the kept ones are exactly the nearest.
TEST(PreprocessAv2, TruncationKeepsExactlyTheNearest) {
  auto w = std::make_unique<Work>();
  SceneInput& s = w->scene;
  s = SceneInput{};
  s.time_s = 1.0;
  // 30 parallel lanes along x, 3 m apart, from x = -60 to 60.
  s.num_lanes = 30;
  for (int l = 0; l < s.num_lanes; ++l) {
    s.lanes[l].id = 1000 + l;
    for (int p = 0; p < kLanePoints; ++p) {
      s.lanes[l].centerline[p][0] = 500.0 - 60.0 + 120.0 * p / (kLanePoints - 1);
      s.lanes[l].centerline[p][1] = 200.0 + 3.0 * (l - 15);
    }
  }
  // 100 agents, on the lanes, at distinct distances from the target (track 7).
  s.num_tracks = 100;
  for (int i = 0; i < s.num_tracks; ++i) {
    sharp::scene::Track& t = s.tracks[i];
    t.id = 100 + i;
    t.type = ObjectType::kVehicle;
    const double x = 500.0 + 0.37 * ((i * 37) % 100 - 50);
    const double y = 200.0 + 3.0 * ((i % 30) - 15);
    for (int k = 0; k < kHistoryFrames; ++k) t.frames[k] = {x - 0.1 * (9 - k), y, 0.0, 1.0, 0.0, true};
  }
  ASSERT_EQ(PrepareScene(s, w->prepared), Status::kOk);
  auto tiny = std::make_unique<ModelInput<Tiny>>();
  auto info = std::make_unique<PreprocessInfo<Tiny>>();
  ASSERT_EQ(PreprocessTarget(w->prepared, 107, w->scratch, *tiny, *info), Status::kOk);
  EXPECT_TRUE(info->truncated && info->agents_truncated && info->lanes_truncated);
  EXPECT_EQ(info->official_num_agents, 100);
  EXPECT_EQ(info->official_num_lanes, 30);
  // Expected: the 3 nearest others by float32 distance, in input order.
  const float ox = static_cast<float>(s.tracks[7].frames[9].x), oy = static_cast<float>(s.tracks[7].frames[9].y);
  std::vector<std::pair<float, int>> d;
  for (int i = 0; i < s.num_tracks; ++i) {
    if (i == 7) continue;
    const float dx = static_cast<float>(s.tracks[i].frames[9].x) - ox;
    const float dy = static_cast<float>(s.tracks[i].frames[9].y) - oy;
    d.push_back({std::sqrt(std::fma(dy, dy, dx * dx)), i});
  }
  std::sort(d.begin(), d.end());
  std::vector<int> want = {d[0].second, d[1].second, d[2].second};
  std::sort(want.begin(), want.end());
  EXPECT_EQ(tiny->agent_ids[0], 107);
  EXPECT_EQ(info->agent_track_index[0], 7);
  for (int r = 1; r < 4; ++r) EXPECT_EQ(info->agent_track_index[r], want[static_cast<size_t>(r - 1)]) << r;
  // Lanes: the target is on lane 7; every lane has points at the same x, so
  // lane distances grow with |l - 7|: 7, 6 and 8, 5 and 9, 4 and 10, then the
  // exact tie 3 / 11 goes to the lower input index.
  std::vector<int> lanes;
  for (int r = 0; r < 8; ++r) lanes.push_back(info->lane_index[r]);
  EXPECT_EQ(lanes, (std::vector<int>{3, 4, 5, 6, 7, 8, 9, 10}));
}

// The outlier rule on a made-up scene: two lanes along x (y = 0 and 3.5 m,
// x from -50 to 50 m), the target and three agents on them, four agents
// standing at least 8 m from every lane point: those four are counted, not
// one beyond the 150 m radius nor one unobserved at the current frame.
TEST(PreprocessAv2, CountsTheAgentsTheOutlierRuleDrops) {
  auto w = std::make_unique<Work>();
  SceneInput& s = w->scene;
  s = SceneInput{};
  s.time_s = 1.0;
  s.num_lanes = 2;
  for (int l = 0; l < 2; ++l) {
    s.lanes[l].id = 10 + l;
    for (int p = 0; p < kLanePoints; ++p) {
      s.lanes[l].centerline[p][0] = 500.0 - 50.0 + 100.0 * p / (kLanePoints - 1);
      s.lanes[l].centerline[p][1] = 200.0 + 3.5 * l;
    }
  }
  const double at[][2] = {{0, 0},   {5, 1.5},  {-30, 3.5}, {40, 0},     // the target (id 100), 3 on the lanes
                          {10, 12}, {-20, -9}, {30, 40},   {0, 100},    // 4 outliers
                          {0, 160}, {20, -20}};                         // beyond 150 m; unobserved now
  s.num_tracks = 10;
  for (int i = 0; i < s.num_tracks; ++i) {
    s.tracks[i].id = 100 + i;
    s.tracks[i].type = ObjectType::kVehicle;
    for (int k = 0; k < kHistoryFrames; ++k) {
      s.tracks[i].frames[k] = {500.0 + at[i][0] - 0.1 * (9 - k), 200.0 + at[i][1], 0.0, 1.0, 0.0, true};
    }
  }
  s.tracks[9].frames[9].valid = false;
  ASSERT_EQ(PrepareScene(s, w->prepared), Status::kOk);
  ASSERT_EQ(PreprocessTarget(w->prepared, 100, w->scratch, w->input, w->info), Status::kOk);
  EXPECT_EQ(w->info.num_outliers, 4);
  EXPECT_EQ(w->info.official_num_agents, 4);
  EXPECT_EQ(w->input.num_agents, 4);
  EXPECT_FALSE(w->info.truncated);
  for (int r = 0; r < 4; ++r) EXPECT_EQ(w->input.agent_ids[r], 100 + r);
  // Without the four, nothing is dropped.
  s.num_tracks = 4;
  ASSERT_EQ(PrepareScene(s, w->prepared), Status::kOk);
  ASSERT_EQ(PreprocessTarget(w->prepared, 100, w->scratch, w->input, w->info), Status::kOk);
  EXPECT_EQ(w->info.num_outliers, 0);
  EXPECT_EQ(w->input.num_agents, 4);
}

// ---------------------------------------------------------------------------
// Input statuses.

class PreprocessStatus : public ::testing::Test {
 protected:
  void SetUp() override {
    w_ = std::make_unique<Work>();
    SceneInput& s = w_->scene;
    s = SceneInput{};
    s.time_s = 5.0;
    s.num_lanes = 2;
    for (int l = 0; l < 2; ++l) {
      s.lanes[l].id = 10 + l;
      for (int p = 0; p < kLanePoints; ++p) {
        s.lanes[l].centerline[p][0] = -20.0 + 2.0 * p;
        s.lanes[l].centerline[p][1] = 4.0 * l;
      }
    }
    s.num_tracks = 3;
    for (int i = 0; i < 3; ++i) {
      s.tracks[i].id = i == 2 ? 0 : 50 + i;  // the last is the AV
      s.tracks[i].type = ObjectType::kVehicle;
      for (int k = 0; k < kHistoryFrames; ++k) s.tracks[i].frames[k] = {-5.0 + k + 3 * i, 1.0 * i, 0.1, 10.0, 0.0, true};
    }
    s.num_targets = 1;
    s.target_ids[0] = 50;
  }
  Status Prepare() { return PrepareScene(w_->scene, w_->prepared); }
  Status Run(int64_t id = 50) { return PreprocessTarget(w_->prepared, id, w_->scratch, w_->input, w_->info); }
  SceneInput& scene() { return w_->scene; }
  std::unique_ptr<Work> w_;
};

TEST_F(PreprocessStatus, ValidSceneIsOk) {
  ASSERT_EQ(Prepare(), Status::kOk);
  ASSERT_EQ(Run(), Status::kOk);
  EXPECT_EQ(w_->input.num_agents, 3);
  EXPECT_EQ(w_->input.num_lanes, 2);
  EXPECT_EQ(w_->input.agent_ids[2], 0);
  EXPECT_EQ(w_->input.timestamp, 5.0f);
}

TEST_F(PreprocessStatus, Counts) {
  scene().num_tracks = sharp::scene::kMaxTracks + 1;
  EXPECT_EQ(Prepare(), Status::kSceneTooManyTracks);
  scene().num_tracks = -1;
  EXPECT_EQ(Prepare(), Status::kSceneTooManyTracks);
  SetUp();
  scene().num_lanes = sharp::scene::kMaxLanes + 1;
  EXPECT_EQ(Prepare(), Status::kSceneTooManyLanes);
  SetUp();
  scene().num_targets = sharp::scene::kMaxTargets + 1;
  EXPECT_EQ(Prepare(), Status::kSceneTooManyTargets);
  SetUp();
  scene().num_lanes = 0;
  EXPECT_EQ(Prepare(), Status::kSceneNoLanes);
  EXPECT_EQ(Run(), Status::kSceneNotPrepared);  // a failed PrepareScene leaves it unusable
}

TEST_F(PreprocessStatus, NonFinite) {
  // A bad value in a valid frame of a track drops that track (scene_input.h),
  // the scene is accepted.
  scene().tracks[1].frames[4].x = NAN;
  EXPECT_EQ(Prepare(), Status::kOk);
  SetUp();
  scene().tracks[1].frames[4].vy = INFINITY;
  EXPECT_EQ(Prepare(), Status::kOk);
  SetUp();
  scene().tracks[0].frames[9].heading = -NAN;
  EXPECT_EQ(Prepare(), Status::kOk);
  EXPECT_EQ(Run(), Status::kSceneBadTrack);
  SetUp();
  scene().tracks[0].frames[2].y = 1e39;  // beyond float32
  EXPECT_EQ(Prepare(), Status::kOk);
  EXPECT_EQ(Run(), Status::kSceneBadTrack);
  SetUp();
  scene().lanes[1].centerline[19][1] = NAN;
  EXPECT_EQ(Prepare(), Status::kSceneNonFinite);
  SetUp();
  scene().time_s = INFINITY;
  EXPECT_EQ(Prepare(), Status::kSceneNonFinite);
  SetUp();
  scene().tracks[1].frames[4].valid = false;  // values of an invalid frame are never read
  scene().tracks[1].frames[4].x = NAN;
  scene().tracks[1].frames[4].heading = INFINITY;
  EXPECT_EQ(Prepare(), Status::kOk);
}

TEST_F(PreprocessStatus, BadTypeDuplicateIdDegenerateLane) {
  scene().tracks[1].type = static_cast<ObjectType>(10);
  EXPECT_EQ(Prepare(), Status::kSceneBadObjectType);
  SetUp();
  scene().tracks[2].id = 50;
  EXPECT_EQ(Prepare(), Status::kSceneDuplicateTrackId);
  SetUp();
  scene().lanes[0].centerline[10][0] = scene().lanes[0].centerline[9][0];
  scene().lanes[0].centerline[10][1] = scene().lanes[0].centerline[9][1];
  EXPECT_EQ(Prepare(), Status::kSceneDegenerateLane);
}

TEST_F(PreprocessStatus, Target) {
  EXPECT_EQ(Run(), Status::kSceneNotPrepared);
  ASSERT_EQ(Prepare(), Status::kOk);
  EXPECT_EQ(Run(12345), Status::kSceneTargetNotFound);
  SetUp();
  scene().tracks[0].frames[9].valid = false;
  ASSERT_EQ(Prepare(), Status::kOk);
  EXPECT_EQ(Run(), Status::kSceneTargetNotObserved);
  EXPECT_EQ(Run(51), Status::kOk);  // another target of the same scene still works
  SetUp();
  scene().tracks[0].frames[9].heading = 125.0;
  ASSERT_EQ(Prepare(), Status::kOk);
  EXPECT_EQ(Run(), Status::kSceneHeadingOutOfRange);
  SetUp();
  scene().tracks[0].frames[9].heading = -124.9;
  ASSERT_EQ(Prepare(), Status::kOk);
  EXPECT_EQ(Run(), Status::kOk);
  SetUp();
  for (int k = 0; k < kHistoryFrames; ++k) scene().tracks[0].frames[k].x += 1000.0;  // 1 km from every lane
  ASSERT_EQ(Prepare(), Status::kOk);
  EXPECT_EQ(Run(), Status::kSceneNoLanes);
  EXPECT_EQ(Run(51), Status::kOk);
}

TEST_F(PreprocessStatus, NamesAreDistinct) {
  std::vector<std::string> names;
  for (int v = 300; v <= 311; ++v) {
    names.push_back(StatusName(static_cast<Status>(v)));
    EXPECT_EQ(names.back().rfind("kScene", 0), 0u) << v;
  }
  std::sort(names.begin(), names.end());
  EXPECT_EQ(std::unique(names.begin(), names.end()), names.end());
}

TEST_F(PreprocessStatus, NoHeapAllocation) {
  sharp::testing::AllocationCounter counter;
  ASSERT_EQ(Prepare(), Status::kOk);
  ASSERT_EQ(Run(), Status::kOk);
  ASSERT_EQ(Run(0), Status::kOk);
  EXPECT_EQ(counter.count(), 0u);
}

// ---------------------------------------------------------------------------
// torch_math against torch.sin / torch.cos / torch.atan2 (vectorised blocks).

TEST(TorchMath, MatchesTorchBitForBit) {
  std::map<std::string, NpyArray> z;
  std::string why;
  ASSERT_TRUE(sharp::testing::ReadNpz(GoldenDir() + "/torch_math_cases.npz", &z, &why)) << why;
  const int64_t n = z["theta"].size();
  ASSERT_GT(n, 0);
  const float* th = z["theta"].Data<float>();
  const float* y = z["atan2_y"].Data<float>();
  const float* x = z["atan2_x"].Data<float>();
  int bad = 0;
  for (int64_t i = 0; i < n; ++i) {
    const float s = sharp::scene::torch_math::Sin(th[i]);
    const float c = sharp::scene::torch_math::Cos(th[i]);
    const float a = sharp::scene::torch_math::Atan2(y[i], x[i]);
    bad += std::memcmp(&s, z["sin"].Data<float>() + i, 4) != 0;
    bad += std::memcmp(&c, z["cos"].Data<float>() + i, 4) != 0;
    bad += std::memcmp(&a, z["atan2"].Data<float>() + i, 4) != 0;
  }
  EXPECT_EQ(bad, 0) << "of " << 3 * n;
  EXPECT_TRUE(std::isnan(sharp::scene::torch_math::Sin(125.0f)));
  EXPECT_TRUE(std::isnan(sharp::scene::torch_math::Cos(NAN)));
  EXPECT_EQ(sharp::scene::torch_math::Cos(0.0f), 1.0f);
  EXPECT_TRUE(std::signbit(sharp::scene::torch_math::Sin(-0.0f)));
}

}  // namespace
