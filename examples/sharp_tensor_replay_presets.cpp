// sharp_tensor_replay's single-agent engines, one per preset (a translation
// unit of their own: each instantiation of SharpModel is a large compile).
//
// The custom size set is SHARP_REPLAY_CUSTOM_MODEL, a CustomModel type
// (sharp/engine_config.h); by default the tests' D = 64, 4 heads, K = 4 set
// over AV2 data. A biased custom blob of AV2 data with D = 128, 8 heads,
// encoder depth 2 and K = 4 (what the official code can build) runs too. Build for your own sizes with e.g.
//   cmake -DSHARP_REPLAY_CUSTOM_MODEL="sharp::CustomModel<sharp::Av2Model,96,6,5,3>" ...
// (docs/presets.md).
#include "common/tensor_replay.h"
#include "sharp/engine_config.h"

#ifndef SHARP_REPLAY_CUSTOM_MODEL
#define SHARP_REPLAY_CUSTOM_MODEL sharp::CustomModel<sharp::Av2Model, 64, 4, 4, 2, 2, 1, 1>
#endif

namespace sharp::tools::tensor_replay {
namespace {
// Streams the tool's engines keep: the largest batch it replays.
constexpr int kReplayStreams = 8;
template <class Model, int MaxAgents, int MaxLanes, bool Biased>
using ToolConfig = EngineConfig<Model, Capacity<MaxAgents, MaxLanes, kReplayStreams>, Biased>;
}  // namespace

int ReplayAv2(const Options& opt, const sharp::platform::AlignedFile& blob, bool biased, bool large) {
  if (large) {
    return biased ? Replay<ToolConfig<Av2Model, 128, 512, true>>(opt, blob)
                  : Replay<ToolConfig<Av2Model, 128, 512, false>>(opt, blob);
  }
  return biased ? Replay<ToolConfig<Av2Model, 64, 256, true>>(opt, blob)
                : Replay<ToolConfig<Av2Model, 64, 256, false>>(opt, blob);
}

int ReplayAv1(const Options& opt, const sharp::platform::AlignedFile& blob, bool biased) {
  return biased ? Replay<ToolConfig<Av1Model, 64, 256, true>>(opt, blob)
                : Replay<ToolConfig<Av1Model, 64, 256, false>>(opt, blob);
}

int ReplayNuscenes(const Options& opt, const sharp::platform::AlignedFile& blob, bool biased) {
  return biased ? Replay<ToolConfig<NuscenesModel, 64, 128, true>>(opt, blob)
                : Replay<ToolConfig<NuscenesModel, 64, 128, false>>(opt, blob);
}

namespace {
// The largest non-official size set the official code builds (its decoder
// fixes D = 128 and 8 heads): AV2 with encoder depth 2 and K = 4, the
// official preset goldens' custom case (biased only).
using OfficialBuildableCustom = CustomModel<Av2Model, 128, 8, 4, 2>;

template <class Cfg>
bool Takes(const sharp::platform::AlignedFile& blob) {
  static WeightBlob probe;
  return LoadWeightBlob(blob.data(), blob.size(), Cfg::kModel, &probe) == Status::kOk;
}
}  // namespace

int ReplayCustom(const Options& opt, const sharp::platform::AlignedFile& blob, bool biased) {
  using OfficialCfg = ToolConfig<OfficialBuildableCustom, 64, 256, true>;
  if (biased && !Takes<ToolConfig<SHARP_REPLAY_CUSTOM_MODEL, 64, 256, true>>(blob) && Takes<OfficialCfg>(blob)) {
    return Replay<OfficialCfg>(opt, blob);
  }
  return biased ? Replay<ToolConfig<SHARP_REPLAY_CUSTOM_MODEL, 64, 256, true>>(opt, blob)
                : Replay<ToolConfig<SHARP_REPLAY_CUSTOM_MODEL, 64, 256, false>>(opt, blob);
}

}  // namespace sharp::tools::tensor_replay
