// How the world-frame preprocessing of the AV1 and nuScenes presets treats the
// official datasets' look-ahead quirks (docs/presets_data.md, quirks P6, P9,
// P10).
//
// The official Av1Dataset and NusDataset read values that a real-time system
// does not have when it predicts: the AV1 focal heading is measured from the
// first frame of the 5 s log (P9), the AV1 agent headings come from frames
// after the window at the split points 10/15/20 (P10), and the nuScenes
// heading the model reads is the one at the last FUTURE frame of the dataset
// window (P6). The networks were trained on those values.
#pragma once

#include <cstdint>

namespace sharp {
namespace scene {

enum class QuirkMode : uint8_t {
  // Every value comes from the window itself (what an online system can do).
  // Equal to the official values at the first AV1 split point (k = 5);
  // elsewhere a different, causal input.
  kCausal = 0,
  // The caller supplies the dataset's values in the extra fields of the
  // preset's Track (scene_input_av1.h, scene_input_nuscenes.h); the result is
  // the official preprocessing of that window. For replaying logs and for
  // parity with the official code, not for a vehicle.
  kOfficialReplay = 1,
};

}  // namespace scene
}  // namespace sharp
