// The model configuration a weight blob must match, and the dataset presets.
//
// A plain value type so that the same check serves compile-time engine
// configurations (which expose theirs as a constexpr ModelConfig) and tools
// that learn the configuration at run time. Field names equal the blob's
// config keys (codegen/sharp_codegen/layout.py, CONFIG_KEYS).
#pragma once

#include <cstdint>

namespace sharp {

// The official model families (conf/model/Sharp_{av2,av1,nus}.yaml) and any
// other size set (a smaller network trained by an integrator).
enum class Preset { kAv2, kAv1, kNuscenes, kCustom };

// The blob's `preset` string of each preset.
constexpr const char* PresetName(Preset p) {
  return p == Preset::kAv2 ? "av2" : p == Preset::kAv1 ? "av1" : p == Preset::kNuscenes ? "nus" : "custom";
}

struct ModelConfig {
  const char* preset;
  int64_t embed_dim;
  int64_t num_heads;
  int64_t mlp_hidden;
  int64_t num_modes;
  int64_t future_steps;
  int64_t history_steps;
  int64_t actor_types;
  int64_t hist_features;
  int64_t pose_features;
  int64_t lane_points;
  int64_t encoder_depth;
  int64_t decoder_depth;
  int64_t target_depth;
  int64_t interaction_depth;
  int64_t target_offset;
  int64_t biased_interaction;
  int64_t multi_agent;
  double frame_rate;
  double radius;
};

// The official AV2 single-agent model (conf/model/Sharp_av2.yaml).
inline constexpr ModelConfig kAv2ModelConfig = {
    "av2", 128, 8, 512, 6, 100, 10, 4, 5, 48, 20, 4, 3, 2, 2, 59, 1, 0, 0.1, 150.0};

// The same network without the learned same-instance bias.
inline constexpr ModelConfig kAv2UnbiasedModelConfig = {
    "av2", 128, 8, 512, 6, 100, 10, 4, 5, 48, 20, 4, 3, 2, 2, 59, 0, 0, 0.1, 150.0};

// The official AV2 multi-agent model (conf/model/Sharp_ma.yaml): the AV2
// network plus decoder.new_mode_embed and the global consistency module.
inline constexpr ModelConfig kAv2MaModelConfig = {
    "av2", 128, 8, 512, 6, 100, 10, 4, 5, 48, 20, 4, 3, 2, 2, 59, 1, 1, 0.1, 150.0};

// The multi-agent network without the learned same-instance bias.
inline constexpr ModelConfig kAv2MaUnbiasedModelConfig = {
    "av2", 128, 8, 512, 6, 100, 10, 4, 5, 48, 20, 4, 3, 2, 2, 59, 0, 1, 0.1, 150.0};

// The official Argoverse 1 model (conf/model/Sharp_av1.yaml, dm = av1):
// 5-step windows at 10 Hz, 45 future steps, no speed feature, 10-point lanes.
inline constexpr ModelConfig kAv1ModelConfig = {
    "av1", 128, 8, 512, 6, 45, 5, 4, 4, 48, 10, 4, 3, 2, 2, 29, 1, 0, 0.1, 150.0};

// The official nuScenes model (conf/model/Sharp_nus.yaml, dm = nus): 2-step
// windows at 2 Hz, 16 future steps, K = 5, 7 actor-type rows, 100 m radius.
inline constexpr ModelConfig kNuscenesModelConfig = {
    "nus", 128, 8, 512, 5, 16, 2, 7, 4, 48, 20, 4, 3, 2, 2, 11, 1, 0, 0.5, 100.0};

}  // namespace sharp
