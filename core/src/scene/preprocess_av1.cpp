// Preprocessing of the AV1 preset: see sharp/scene/preprocess_av1.h.
// The AV1 rules as traits of the shared steps (prepare_common.h,
// target_tokens.h); each float expression names the official line
// (src/datamodules/av1_dataset.py) it reproduces.
#include "sharp/scene/preprocess_av1.h"

#include <cmath>

#include "prepare_common.h"
#include "preset_common.h"
#include "sharp/scene/torch_math.h"
#include "target_tokens.h"

namespace sharp {
namespace scene {
namespace av1 {
namespace {

using preset::ToFloat;

// A point of the extractor's x_positions: float32, (0, 0) where unobserved.
bool PointToFloat(const PointFrame& p, float* xy, bool* ok) {
  xy[0] = xy[1] = 0.0f;
  if (!p.valid) return false;
  *ok = *ok && ToFloat(p.x, &xy[0]) && ToFloat(p.y, &xy[1]) && preset::InWorld(p.x, p.y);
  return true;
}

struct Av1 {
  using Frame = preset::Frame64;
  static constexpr float kLaneBox = 150.0f;  // av1_stream.yaml radius
  static constexpr double kRadius = 150.0;   // the same, against the float64 distance (L67-68)
  static constexpr bool kOutlierRule = true;  // L110-113
  static constexpr int kLanePivot = 4;        // l_pos[:, 4:6]: lane center and angle

  // Av1Extractor: positions only, .float(); the quirk fields (theta's anchor,
  // the heading points) from the caller (kOfficialReplay) or the window.
  static Status ReadTrack(const SceneInput& scene, int i, PreparedScene& out, bool* ok) {
    const Track& tr = scene.tracks[i];
    out.track_id[i] = tr.id;
    int prev = -1;
    int first = -1;
    for (int t = 0; t < kHistoryFrames; ++t) {
      out.valid[i][t] = PointToFloat(tr.frames[t], out.xy[i][t], ok);
      if (!out.valid[i][t] || !*ok) continue;
      *ok = preset::PlausibleStep(out.xy[i][t], prev >= 0 ? out.xy[i][prev] : nullptr, t - prev, kFrameS);
      prev = t;
      if (first < 0) first = t;
    }
    if (scene.quirks == QuirkMode::kOfficialReplay) {
      // L58-60: x_positions[0, 0] (the extractor's zeros where unobserved);
      // L77-80: window indices k - 1, k - 2.
      PointToFloat(tr.theta_anchor, out.anchor_xy[i], ok);
      const bool a = PointToFloat(tr.heading_frames[0], out.head_xy[i][0], ok);
      const bool b = PointToFloat(tr.heading_frames[1], out.head_xy[i][1], ok);
      out.head_valid[i] = a && b;
    } else {
      // Causal: the first valid window frame; window frames 3 and 4 (= the
      // official values at k = 5, where the window starts at log frame 0).
      for (int c = 0; c < 2; ++c) {
        out.anchor_xy[i][c] = first >= 0 ? out.xy[i][first][c] : 0.0f;
        out.head_xy[i][0][c] = out.xy[i][kHistoryFrames - 2][c];
        out.head_xy[i][1][c] = out.xy[i][kHistoryFrames - 1][c];
      }
      out.head_valid[i] = out.valid[i][kHistoryFrames - 2] && out.valid[i][kHistoryFrames - 1];
    }
    return Status::kOk;
  }
  static void ClearTrack(int i, PreparedScene& out) { out.head_valid[i] = false; }

  // L58-66: origin (float64 of float32), theta = atan2 of the float32 heading
  // vector in float64, rotate_mat in float64; the model gets theta.float() (L159).
  static Status Focal(const PreparedScene& scene, int target, Frame* f, float* theta) {
    constexpr int kLast = kHistoryFrames - 1;
    const float ox = scene.xy[target][kLast][0];
    const float oy = scene.xy[target][kLast][1];
    const float hx = ox - scene.anchor_xy[target][0];
    const float hy = oy - scene.anchor_xy[target][1];
    const double theta_d = std::atan2(static_cast<double>(hy), static_cast<double>(hx));
    *f = Frame{static_cast<double>(ox), static_cast<double>(oy), std::cos(theta_d), std::sin(theta_d)};
    *theta = static_cast<float>(theta_d);
    return Status::kOk;
  }
  static const float* Speed(const PreparedScene&, int) { return nullptr; }  // no speed feature
  static int32_t Type(const PreparedScene&, int) { return 0; }              // L140: x_attr zeros
  // L77-80, L141: one heading of the rotated heading points, repeated over
  // every x_angles entry; 0 unless both points are observed.
  static void Headings(const detail::OutputView& out, int r, const Frame& f, const PreparedScene& scene, int j,
                       float) {
    float head = 0.0f;
    if (scene.head_valid[j]) {
      float ax, ay, bx, by;
      preset::Rotate(f, static_cast<double>(scene.head_xy[j][0][0]), static_cast<double>(scene.head_xy[j][0][1]), &ax,
                     &ay);
      preset::Rotate(f, static_cast<double>(scene.head_xy[j][1][0]), static_cast<double>(scene.head_xy[j][1][1]), &bx,
                     &by);
      head = preset::WrapHeading(torch_math::Atan2(by - ay, bx - ax), 0.0f);
    }
    for (int a = 0; a < out.angle_steps; ++a) out.x_angles[r * out.angle_steps + a] = head;
  }
};

}  // namespace

Status PrepareScene(const SceneInput& scene, PreparedScene& out) { return preset::PrepareSceneWith<Av1>(scene, out); }

namespace detail {

Status PreprocessTarget(const PreparedScene& scene, int64_t target_id, PreprocessScratch& ws,
                        const OutputView& out) {
  return preset::PreprocessTargetWith<Av1>(scene, target_id, ws, out);
}

}  // namespace detail
}  // namespace av1
}  // namespace scene
}  // namespace sharp
