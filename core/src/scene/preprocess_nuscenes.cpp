// Preprocessing of the nuScenes preset: see sharp/scene/preprocess_nuscenes.h.
// The nuScenes rules as traits of the shared steps (prepare_common.h,
// target_tokens.h); each float expression names the official line
// (src/datamodules/nus_dataset.py) it reproduces.
#include "sharp/scene/preprocess_nuscenes.h"

#include <cmath>
#include <cstring>

#include "prepare_common.h"
#include "preset_common.h"
#include "sharp/scene/torch_math.h"
#include "target_tokens.h"

namespace sharp {
namespace scene {
namespace nuscenes {
namespace {

using preset::ToFloat;

bool Contains(const char* s, const char* sub) { return std::strstr(s, sub) != nullptr; }

}  // namespace

int32_t CategoryId(const char* n) {
  if (n == nullptr) return 5;
  // getCatId (nus_extractor.py L22-42), same tests in the same order.
  if (Contains(n, "vehicle.car")) return 0;
  if (Contains(n, "vehicle.ego")) return 0;
  if (Contains(n, "vehicle.bicycle")) return 2;
  if (Contains(n, "vehicle.other") || Contains(n, "vehicle.unknown") || Contains(n, "vehicle.bus.rigid") ||
      Contains(n, "vehicle.construction") || Contains(n, "vehicle.trailer")) {
    return 3;
  }
  if (Contains(n, "human")) return 1;
  if (Contains(n, "vehicle.truck")) return 3;
  if (Contains(n, "vehicle.motorcycle")) return 3;
  if (Contains(n, "animal")) return 4;
  if (Contains(n, "object") || Contains(n, "static.manmade")) return 4;
  return 5;
}

namespace {

struct Nuscenes {
  using Frame = preset::Frame64;
  static constexpr float kLaneBox = 100.0f;  // nus_stream.yaml radius
  static constexpr double kRadius = 100.0;   // the same, against the float64 distance (L62-65)
  static constexpr bool kOutlierRule = false;  // the official nuScenes dataset has none
  static constexpr int kLanePivot = 4;         // lane center and angle from points 4, 5 (L79-83)

  // processAgentData: position and heading .float(), the category; the
  // heading the model reads from the caller (kOfficialReplay) or the window.
  static Status ReadTrack(const SceneInput& scene, int i, PreparedScene& out, bool* ok) {
    const Track& tr = scene.tracks[i];
    if (tr.category < 0 || tr.category >= kActorTypes) return Status::kSceneBadObjectType;
    out.track_id[i] = tr.id;
    out.category[i] = tr.category;
    int prev = -1;
    for (int t = 0; t < kHistoryFrames; ++t) {
      const TrackFrame& fr = tr.frames[t];
      out.valid[i][t] = fr.valid;
      out.xy[i][t][0] = out.xy[i][t][1] = 0.0f;  // the extractor's zeros where unobserved
      out.heading[i][t] = 0.0f;
      if (!fr.valid || !*ok) continue;
      *ok = ToFloat(fr.x, &out.xy[i][t][0]) && ToFloat(fr.y, &out.xy[i][t][1]) &&
            ToFloat(fr.heading, &out.heading[i][t]) && preset::InWorld(fr.x, fr.y) &&
            preset::PlausibleStep(out.xy[i][t], prev >= 0 ? out.xy[i][prev] : nullptr, t - prev, kFrameS);
      prev = t;
    }
    if (scene.quirks == QuirkMode::kOfficialReplay) {
      out.end_valid[i] = tr.window_end_heading.valid;
      out.end_heading[i] = 0.0f;
      if (out.end_valid[i]) *ok = *ok && ToFloat(tr.window_end_heading.heading, &out.end_heading[i]);
    } else {
      out.end_valid[i] = out.valid[i][kHistoryFrames - 1];
      out.end_heading[i] = out.heading[i][kHistoryFrames - 1];
    }
    return Status::kOk;
  }
  static void ClearTrack(int i, PreparedScene& out) {
    for (int t = 0; t < kHistoryFrames; ++t) out.heading[i][t] = 0.0f;
    out.end_valid[i] = false;
    out.end_heading[i] = 0.0f;
  }

  // L51-61: origin and theta (float32 values) in float64.
  static Status Focal(const PreparedScene& scene, int target, Frame* f, float* theta) {
    constexpr int kLast = kHistoryFrames - 1;
    *theta = scene.heading[target][kLast];
    if (!(std::fabs(*theta) < torch_math::kTrigArgLimit)) return Status::kSceneHeadingOutOfRange;
    const double theta_d = static_cast<double>(*theta);
    *f = Frame{static_cast<double>(scene.xy[target][kLast][0]), static_cast<double>(scene.xy[target][kLast][1]),
               std::cos(theta_d), std::sin(theta_d)};
    return Status::kOk;
  }
  static const float* Speed(const PreparedScene&, int) { return nullptr; }  // no speed feature
  static int32_t Type(const PreparedScene& scene, int j) { return scene.category[j]; }
  // L68-73, L100-119: the window frames' headings, then the heading the model
  // reads, x_angles[..., -1] (P6). Entries between the window and the last
  // (the official window's future frames) are not read by the model; they
  // repeat it.
  static void Headings(const detail::OutputView& out, int r, const Frame&, const PreparedScene& scene, int j,
                       float theta) {
    constexpr int kLast = kHistoryFrames - 1;
    preset::WriteWindowHeadings(out, r, scene.valid[j], scene.heading[j], theta);
    float* angles = out.x_angles + r * out.angle_steps;
    const float end = scene.end_valid[j] ? preset::WrapHeading(scene.end_heading[j], theta) : 0.0f;
    for (int a = out.angle_steps > kHistoryFrames ? kHistoryFrames : kLast; a < out.angle_steps; ++a) angles[a] = end;
  }
};

}  // namespace

Status PrepareScene(const SceneInput& scene, PreparedScene& out) {
  return preset::PrepareSceneWith<Nuscenes>(scene, out);
}

namespace detail {

Status PreprocessTarget(const PreparedScene& scene, int64_t target_id, PreprocessScratch& ws,
                        const OutputView& out) {
  return preset::PreprocessTargetWith<Nuscenes>(scene, target_id, ws, out);
}

}  // namespace detail
}  // namespace nuscenes
}  // namespace scene
}  // namespace sharp
