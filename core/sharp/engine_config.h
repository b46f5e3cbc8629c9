// Compile-time engine configurations: model sizes and capacities.
//
// Every buffer of the engine is sized from one EngineConfig<Model, Capacity>,
// so the engine is one object of fixed size that the integrator places in
// static storage. A Model names the network's sizes (an official preset, or
// CustomModel over one of them); a Capacity the tokens and streams the engine
// keeps. A configuration that cannot work does not compile (static_asserts
// below, each saying why). docs/presets.md lists the presets and sizes.
#pragma once

#include "sharp/blob/layout.generated.h"
#include "sharp/model_config.h"

namespace sharp {

// ---- Models: the sizes of one network ----------------------------------------
// Float members are also kept as double (…F64) because the blob stores the
// float64 value of the YAML (0.1, not float(0.1)).

// conf/model/Sharp_av2.yaml with av2 data (av2_dataset.py).
struct Av2Model {
  static constexpr Preset kPreset = Preset::kAv2;
  static constexpr int kEmbedDim = 128;
  static constexpr int kNumHeads = 8;
  static constexpr int kMlpHidden = 512;
  static constexpr int kNumModes = 6;
  static constexpr int kFutureSteps = 100;
  static constexpr int kHistorySteps = 10;
  static constexpr int kAngleSteps = 10;  // last axis of x_angles (the model reads its last entry)
  static constexpr int kLanePoints = 20;
  static constexpr int kActorTypes = 4;
  static constexpr bool kHasSpeedFeature = true;
  static constexpr int kHistFeatures = 5;   // dx, dy, dspeed, valid, t
  static constexpr int kPoseFeatures = 48;  // NeRF(4 values, 6 frequencies, sin+cos)
  static constexpr int kEncoderDepth = 4;
  static constexpr int kDecoderDepth = 3;
  static constexpr int kTargetDepth = 2;
  static constexpr int kInteractionDepth = 2;
  static constexpr int kTargetOffset = 59;  // endpoint index of the previous prediction (sharp.py)
  static constexpr double kFrameRateF64 = 0.1;  // seconds per observation frame
  static constexpr double kRadiusF64 = 150.0;   // scene radius, metres
  static constexpr float kFrameRate = static_cast<float>(kFrameRateF64);
  static constexpr float kRadius = static_cast<float>(kRadiusF64);
  static constexpr float kTargetRadius = 30.0f;  // target-centric context radius
  static constexpr float kMaxIdBias = 5.0f;
};

// conf/model/Sharp_av1.yaml (dm = av1) with av1_stream.yaml data: 5 steps at
// 10 Hz, 45 future steps, no speed feature, 10-point AV1 centerlines, x_angles
// repeated 20 times (av1_dataset.py).
struct Av1Model : Av2Model {
  static constexpr Preset kPreset = Preset::kAv1;
  static constexpr int kFutureSteps = 45;
  static constexpr int kHistorySteps = 5;
  static constexpr int kAngleSteps = 20;
  static constexpr int kLanePoints = 10;
  static constexpr bool kHasSpeedFeature = false;
  static constexpr int kHistFeatures = 4;  // dx, dy, valid, t
  static constexpr int kTargetOffset = 29;
};

// conf/model/Sharp_nus.yaml (dm = nus) with nus_stream.yaml data: 2 steps at
// 2 Hz, 16 future steps, K = 5, 7 actor-type rows, 100 m, x_angles of the
// whole 14-frame window (nus_dataset.py never splits it).
struct NuscenesModel : Av2Model {
  static constexpr Preset kPreset = Preset::kNuscenes;
  static constexpr int kNumModes = 5;
  static constexpr int kFutureSteps = 16;
  static constexpr int kHistorySteps = 2;
  static constexpr int kAngleSteps = 14;
  static constexpr int kActorTypes = 7;
  static constexpr bool kHasSpeedFeature = false;
  static constexpr int kHistFeatures = 4;
  static constexpr int kTargetOffset = 11;
  static constexpr double kFrameRateF64 = 0.5;
  static constexpr double kRadiusF64 = 100.0;
  static constexpr float kFrameRate = static_cast<float>(kFrameRateF64);
  static constexpr float kRadius = static_cast<float>(kRadiusF64);
};

// Another network over the data of Dataset (Av2Model, Av1Model or
// NuscenesModel): a team's own, smaller SHARP. The data sizes (T_h, frame,
// features, lanes, radius, target offset, T_f) stay the dataset's; the network
// sizes are the arguments. Depths may be at most the generated layout's
// (blob::kArch*Depth, the official ones).
template <class Dataset, int EmbedDim, int NumHeads, int NumModes, int EncoderDepth = Dataset::kEncoderDepth,
          int DecoderDepth = Dataset::kDecoderDepth, int TargetDepth = Dataset::kTargetDepth,
          int InteractionDepth = Dataset::kInteractionDepth, int MlpHidden = 4 * EmbedDim>
struct CustomModel : Dataset {
  static constexpr Preset kPreset = Preset::kCustom;
  static constexpr int kEmbedDim = EmbedDim;
  static constexpr int kNumHeads = NumHeads;
  static constexpr int kMlpHidden = MlpHidden;
  static constexpr int kNumModes = NumModes;
  static constexpr int kEncoderDepth = EncoderDepth;
  static constexpr int kDecoderDepth = DecoderDepth;
  static constexpr int kTargetDepth = TargetDepth;
  static constexpr int kInteractionDepth = InteractionDepth;
  static_assert(Dataset::kPreset != Preset::kCustom, "a custom model extends an official dataset preset");
};

// ---- Capacities ---------------------------------------------------------------
//   MaxAgents:  agent tokens per focal agent, the focal agent included.
//   MaxLanes:   lane-segment tokens per focal agent.
//   MaxStreams: streams (focal agents) whose state the engine keeps.
template <int MaxAgents, int MaxLanes, int MaxStreams = 1>
struct Capacity {
  static constexpr int kMaxAgents = MaxAgents;
  static constexpr int kMaxLanes = MaxLanes;
  static constexpr int kMaxStreams = MaxStreams;
};

// The blob configuration of a model (ModelConfig, the loader's reference).
template <class Model>
constexpr ModelConfig MakeModelConfig(bool biased, bool multi_agent) {
  return ModelConfig{PresetName(Model::kPreset), Model::kEmbedDim,      Model::kNumHeads,     Model::kMlpHidden,
                     Model::kNumModes,           Model::kFutureSteps,   Model::kHistorySteps, Model::kActorTypes,
                     Model::kHistFeatures,       Model::kPoseFeatures,  Model::kLanePoints,   Model::kEncoderDepth,
                     Model::kDecoderDepth,       Model::kTargetDepth,   Model::kInteractionDepth,
                     Model::kTargetOffset,       biased ? 1 : 0,        multi_agent ? 1 : 0,  Model::kFrameRateF64,
                     Model::kRadiusF64};
}

// ---- The engine configuration -------------------------------------------------
//   Biased: the checkpoint has the learned same-instance bias (id_bias_logit).
template <class Model, class Cap, bool Biased = true>
struct EngineConfig : Model {
  using ModelSizes = Model;
  static constexpr ModelConfig kModel = MakeModelConfig<Model>(Biased, false);

  static constexpr int kHeadDim = Model::kEmbedDim / Model::kNumHeads;
  static constexpr bool kBiasedInteraction = Biased;
  static constexpr int kMaxAgents = Cap::kMaxAgents;
  static constexpr int kMaxLanes = Cap::kMaxLanes;
  static constexpr int kMaxTokens = Cap::kMaxAgents + Cap::kMaxLanes;
  static constexpr int kMaxStreams = Cap::kMaxStreams;

  static_assert(kMaxAgents >= 1, "the focal agent is always a token");
  static_assert(kMaxLanes >= 1, "a scene without lanes makes the model produce NaN");
  static_assert(kMaxStreams >= 1, "at least one stream");
  static_assert(Model::kEmbedDim >= 1 && Model::kNumHeads >= 1 && Model::kMlpHidden >= 1,
                "D, heads and the MLP width must be positive");
  static_assert(Model::kEmbedDim % Model::kNumHeads == 0, "heads must divide the embedding D");
  static_assert(Model::kNumModes >= 1, "K >= 1 modes");
  static_assert(Model::kHistorySteps >= 2 || !Model::kHasSpeedFeature, "speed differences need two steps");
  static_assert(Model::kHistorySteps >= 1 && Model::kAngleSteps >= 1 && Model::kLanePoints >= 2,
                "a window has a step, a heading and a lane at least two points");
  static_assert(Model::kHistFeatures == (Model::kHasSpeedFeature ? 5 : 4),
                "h_proj input is [dx, dy, (dspeed,) valid, t]");
  static_assert(Model::kPoseFeatures == 48, "NeRF of the 4 pose values with 6 frequencies (sin + cos)");
  static_assert(Model::kActorTypes >= 1, "actor_type_embed needs a row");
  static_assert(Model::kTargetOffset >= 4 && Model::kTargetOffset < Model::kFutureSteps,
                "the endpoint heading uses points target_offset-4 and target_offset of a T_f-step prediction");
  static_assert(Model::kFrameRate > 0.0f && Model::kRadius > 0.0f, "positive frame length and radius");
  static_assert(Model::kEncoderDepth >= 1 && Model::kEncoderDepth <= blob::kArchEncoderDepth,
                "encoder depth: 1 .. the layout's (raise it in codegen layout.py and regenerate)");
  static_assert(Model::kDecoderDepth >= 1 && Model::kDecoderDepth <= blob::kArchDecoderDepth,
                "decoder depth: 1 .. the layout's (raise it in codegen layout.py and regenerate)");
  static_assert(Model::kTargetDepth >= 1 && Model::kTargetDepth <= blob::kArchTargetDepth,
                "target-centric depth: 1 .. the layout's (raise it in codegen layout.py and regenerate)");
  static_assert(Model::kInteractionDepth >= 1 && Model::kInteractionDepth <= blob::kArchInteractionDepth,
                "interaction depth: 1 .. the layout's (raise it in codegen layout.py and regenerate)");
};

// ---- Presets ------------------------------------------------------------------
template <int MaxAgents, int MaxLanes, bool Biased = true, int MaxStreams = 1>
using Av2EngineConfig = EngineConfig<Av2Model, Capacity<MaxAgents, MaxLanes, MaxStreams>, Biased>;
template <int MaxAgents, int MaxLanes, bool Biased = true, int MaxStreams = 1>
using Av1EngineConfig = EngineConfig<Av1Model, Capacity<MaxAgents, MaxLanes, MaxStreams>, Biased>;
template <int MaxAgents, int MaxLanes, bool Biased = true, int MaxStreams = 1>
using NuscenesEngineConfig = EngineConfig<NuscenesModel, Capacity<MaxAgents, MaxLanes, MaxStreams>, Biased>;

// The AV2 default: 64 agents (focal included) and 256 lanes per focal agent.
// Why: a typical AV2 scene inside the official 150 m radius is about 40 agents
// and 180 lane segments (the sizing the customer gave); 64/256 leaves headroom
// above it, with powers of two for the buffers. Larger scenes are truncated to
// the tokens nearest the target (see docs/). The sizing is argued in docs/.
// One stream: the model-level default (SharpModel, one focal agent). A
// WorldEngine keeps one stream slot per target, so use Av2WorldDefault there:
// with Av2Default a second target of a step gets kEngineSlotsFull in its row.
using Av2Default = Av2EngineConfig<64, 256>;

// The world-frame default (WorldEngine, the C API's sharp_world_engine): the
// AV2 default with 16 target streams. Why 16: AV2 scenes score 1 focal + a
// few agents, and an ECU predicts the tracks near its path; 16 leaves room
// for both at ~170 KiB per extra stream. A 17th concurrent target gets
// kEngineSlotsFull in its row (the step itself is kOk): size MaxStreams to
// the integrator's target list.
using Av2WorldDefault = Av2EngineConfig<64, 256, true, 16>;

// The AV1 default: 64 agents, 256 lanes. Same 150 m radius and urban
// (Miami/Pittsburgh) maps as AV2, with 10-point centerlines that are about as
// long as AV2's segments; the AV1 agent filter (within 5 m of a lane) only
// removes agents. docs/presets.md.
using Av1Default = Av1EngineConfig<64, 256>;

// The nuScenes default: 64 agents, 128 lanes. The 100 m radius covers 0.44x
// the area of 150 m, and nuScenes annotates fewer agents per scene (about 30
// near the ego in busy Boston/Singapore scenes) but includes parked cars, so
// agents keep 64; lanes, resampled to 20 points, halve. docs/presets.md.
using NuscenesDefault = NuscenesEngineConfig<64, 128>;

}  // namespace sharp

namespace sharp {

// The official AV2 multi-agent model (conf/model/Sharp_ma.yaml: the AV2
// network plus `decoder.new_mode_embed` and the global consistency module).
//   MaxRows:    rows (agents predicted jointly) per scene, the reference agent
//               included; the consistency module's capacity.
//   MaxStreams: row streams kept (one per agent that is a row); at least MaxRows.
// Every single-agent size and capacity is the AV2 one (MaxAgents and MaxLanes
// per row).
template <int MaxAgents, int MaxLanes, int MaxRows = 8, bool Biased = true, int MaxStreams = MaxRows>
struct Av2MaEngineConfig : Av2EngineConfig<MaxAgents, MaxLanes, Biased, MaxStreams> {
  static constexpr ModelConfig kModel = MakeModelConfig<Av2Model>(Biased, true);
  static constexpr bool kMultiAgent = true;
  static constexpr int kMaxRows = MaxRows;
  static constexpr int kConsistencyHidden = 256;  // loc/pi hidden width of the consistency module

  static_assert(MaxRows >= 1, "the reference agent is always a row");
  static_assert(MaxStreams >= MaxRows, "every row of a scene needs its own stream");
  static_assert(kModel.multi_agent == 1, "multi-agent model config");
};

// The AV2 multi-agent default: 8 rows of 64 agents / 256 lanes each.
// Why 8: AV2 scenes have 1 focal + at most a few scored agents (typically 1-5).
using Av2MaDefault = Av2MaEngineConfig<64, 256>;

}  // namespace sharp
