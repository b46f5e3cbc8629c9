// Compile-time engine configurations: model sizes and capacities.
//
// Every buffer of the engine is sized from one of these, so the engine is one
// object of fixed size that the integrator places in static storage. A
// configuration that cannot work does not compile.
#pragma once

#include "sharp/blob/layout.generated.h"
#include "sharp/model_config.h"

namespace sharp {

// AV2 model (conf/model/Sharp_av2.yaml) with the given capacities.
//   MaxAgents: agent tokens per focal agent, the focal agent included.
//   MaxLanes:  lane-segment tokens per focal agent.
//   Biased:    checkpoint has the learned same-instance bias (id_bias_logit).
//   MaxStreams: streams (focal agents) whose state the engine keeps.
template <int MaxAgents, int MaxLanes, bool Biased = true, int MaxStreams = 1>
struct Av2EngineConfig {
  static constexpr ModelConfig kModel = Biased ? kAv2ModelConfig : kAv2UnbiasedModelConfig;

  static constexpr int kEmbedDim = 128;
  static constexpr int kNumHeads = 8;
  static constexpr int kHeadDim = kEmbedDim / kNumHeads;
  static constexpr int kMlpHidden = 512;
  static constexpr int kNumModes = 6;
  static constexpr int kFutureSteps = 100;
  static constexpr int kHistorySteps = 10;
  static constexpr int kLanePoints = 20;
  static constexpr int kActorTypes = 4;
  static constexpr int kHistFeatures = 5;  // dx, dy, dspeed, valid, t
  static constexpr int kPoseFeatures = 48;  // NeRF(4 values, 6 frequencies, sin+cos)
  static constexpr int kEncoderDepth = 4;
  static constexpr int kDecoderDepth = 3;
  static constexpr int kTargetDepth = 2;
  static constexpr int kInteractionDepth = 2;
  static constexpr int kTargetOffset = 59;    // endpoint index of the previous prediction
  static constexpr float kFrameRate = 0.1f;   // seconds per observation frame
  static constexpr float kTargetRadius = 30.0f;
  static constexpr float kMaxIdBias = 5.0f;
  static constexpr bool kBiasedInteraction = Biased;

  static constexpr int kMaxAgents = MaxAgents;
  static constexpr int kMaxLanes = MaxLanes;
  static constexpr int kMaxTokens = MaxAgents + MaxLanes;
  static constexpr int kMaxStreams = MaxStreams;

  static_assert(MaxAgents >= 1, "the focal agent is always a token");
  static_assert(MaxLanes >= 1, "a scene without lanes makes the model produce NaN");
  static_assert(MaxStreams >= 1, "at least one stream");
  static_assert(kEmbedDim % kNumHeads == 0, "heads must divide the embedding");
  static_assert(kTargetOffset >= 4 && kTargetOffset < kFutureSteps, "endpoint angle uses points offset-4 and offset");
  static_assert(kEncoderDepth == blob::kArchEncoderDepth && kDecoderDepth == blob::kArchDecoderDepth &&
                    kTargetDepth == blob::kArchTargetDepth && kInteractionDepth == blob::kArchInteractionDepth,
                "depths must match the generated weight layout");
  static_assert(kModel.embed_dim == kEmbedDim && kModel.num_modes == kNumModes &&
                    kModel.future_steps == kFutureSteps && kModel.history_steps == kHistorySteps,
                "model config and engine sizes disagree");
};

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
  static constexpr ModelConfig kModel = Biased ? kAv2MaModelConfig : kAv2MaUnbiasedModelConfig;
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
