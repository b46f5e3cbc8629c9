// Preprocessing of one target: see sharp/scene/preprocess.h for what and why.
//
// The AV2 rules as traits of the shared steps (prepare_common.h,
// target_tokens.h; their arithmetic preset_common.h). Every float expression
// reproduces one PyTorch kernel of the official code bit for bit (reference
// platform in preprocess.h). The core is compiled with -ffp-contract=off:
// a * b + c is two roundings, std::fma one.
#include "sharp/scene/preprocess.h"

#include <cmath>

#include "prepare_common.h"
#include "preset_common.h"
#include "sharp/scene/torch_math.h"
#include "target_tokens.h"

namespace sharp {
namespace scene {
namespace {

using preset::ToFloat;

// One valid frame of a track in float32 (xy, heading, speed), false where a
// value is NaN/Inf/beyond float32 or breaks a plausibility limit
// (scene_input.h). prev_xy: the previous valid frame (null: none), `gap`
// frames earlier.
bool PlausibleFrame(const TrackFrame& fr, const float* prev_xy, int gap, float* xy, float* heading, float* speed) {
  float vx, vy;
  if (!ToFloat(fr.x, &xy[0]) || !ToFloat(fr.y, &xy[1]) || !ToFloat(fr.heading, heading) || !ToFloat(fr.vx, &vx) ||
      !ToFloat(fr.vy, &vy)) {
    return false;
  }
  if (!preset::InWorld(fr.x, fr.y)) return false;
  *speed = preset::Norm2(vx, vy);  // torch.norm(velocity.float(), dim=1)
  if (!(*speed <= static_cast<float>(kMaxSpeedMps))) return false;
  return preset::PlausibleStep(xy, prev_xy, gap, kFrameS);
}

struct Av2 {
  using Frame = preset::Frame32;
  static constexpr float kLaneBox = 150.0f;  // Av2Dataset radius
  static constexpr float kRadius = 150.0f;   // the same, against the float32 distance
  static constexpr bool kOutlierRule = true;
  static constexpr int kLanePivot = 9;  // l_pos[:, 9:11]: lane center and angle

  // Av2Extractor: every value .float(), the speed of the float32 velocity, the
  // combined type.
  static Status ReadTrack(const SceneInput& scene, int i, PreparedScene& out, bool* ok) {
    const Track& tr = scene.tracks[i];
    const int type = static_cast<int>(tr.type);
    if (type < 0 || type >= kNumObjectTypes) return Status::kSceneBadObjectType;
    out.track_id[i] = tr.id;
    out.combined_type[i] = CombinedType(tr.type);
    int prev = -1;  // the previous valid frame
    for (int t = 0; t < kHistoryFrames; ++t) {
      const TrackFrame& fr = tr.frames[t];
      out.valid[i][t] = fr.valid;
      out.xy[i][t][0] = out.xy[i][t][1] = 0.0f;  // the extractor's zeros where invalid
      out.heading[i][t] = 0.0f;
      out.speed[i][t] = 0.0f;
      if (!fr.valid || !*ok) continue;
      *ok = PlausibleFrame(fr, prev >= 0 ? out.xy[i][prev] : nullptr, t - prev, out.xy[i][t], &out.heading[i][t],
                           &out.speed[i][t]);
      prev = t;
    }
    return Status::kOk;
  }
  static void ClearTrack(int i, PreparedScene& out) {
    for (int t = 0; t < kHistoryFrames; ++t) out.heading[i][t] = out.speed[i][t] = 0.0f;
  }

  // origin = x_positions[idx, step - 1], theta = x_angles[idx, step - 1];
  // cos/sin in float32 as torch (SLEEF).
  static Status Focal(const PreparedScene& scene, int target, Frame* f, float* theta) {
    constexpr int kLast = kHistoryFrames - 1;
    *theta = scene.heading[target][kLast];
    if (!(std::fabs(*theta) < torch_math::kTrigArgLimit)) return Status::kSceneHeadingOutOfRange;
    *f = Frame{scene.xy[target][kLast][0], scene.xy[target][kLast][1], torch_math::Cos(*theta),
               torch_math::Sin(*theta)};
    return Status::kOk;
  }
  static const float* Speed(const PreparedScene& scene, int j) { return scene.speed[j]; }
  static int32_t Type(const PreparedScene& scene, int j) { return scene.combined_type[j]; }
  // Every frame's own heading, relative to theta.
  static void Headings(const detail::OutputView& out, int r, const Frame&, const PreparedScene& scene, int j,
                       float theta) {
    preset::WriteWindowHeadings(out, r, scene.valid[j], scene.heading[j], theta);
  }
};

}  // namespace

Status PrepareScene(const SceneInput& scene, PreparedScene& out) { return preset::PrepareSceneWith<Av2>(scene, out); }

namespace detail {

Status PreprocessTarget(const PreparedScene& scene, int64_t target_id, PreprocessScratch& ws,
                        const OutputView& out) {
  return preset::PreprocessTargetWith<Av2>(scene, target_id, ws, out);
}

}  // namespace detail
}  // namespace scene
}  // namespace sharp
