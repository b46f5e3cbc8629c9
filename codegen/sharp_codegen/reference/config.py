"""Hyper-parameters of one SHARP preset.

The official code spreads these over constructor arguments and constants
(`dm == "av2"` switches, hard-coded depths, `target_offset`, `max_distance`);
collecting them in one frozen dataclass lets other presets (AV1, nuScenes) be
added later without touching the modules.
"""
from dataclasses import dataclass, replace


@dataclass(frozen=True)
class SharpConfig:
    embed_dim: int = 128            # D
    num_modes: int = 6              # K
    future_steps: int = 100         # T_f
    history_steps: int = 10         # T_h (steps per history window; fixed by the data, not a weight shape)
    num_heads: int = 8
    mlp_ratio: float = 4.0
    encoder_depth: int = 4          # agent encoder (h_embed) and scene encoder (blocks)
    decoder_depth: int = 3          # rounds of decoder cross-attention
    target_blocks: int = 2          # target-centric self-attention blocks
    interaction_blocks: int = 2     # InterBlocks per InteractionModule
    num_actor_types: int = 4
    history_features: int = 5       # h_proj input: [dx, dy, dspeed, valid, t] (AV2); 4 without dspeed
    lane_point_features: int = 3    # [x - cx, y - cy, valid]
    pose_dim: int = 4               # [dt, dtheta, dx, dy]
    nerf_frequencies: int = 6       # 2^0 .. 2^5
    frame_rate: float = 0.1         # seconds per prediction step (relay index)
    target_offset: int = 59         # trajectory index used as the target endpoint (AV2)
    target_heading_lag: int = 4     # endpoint heading from points target_offset and target_offset - 4
    radius: float = 150.0           # preprocessing radius (not used inside the network)
    max_target_distance: float = 30.0
    max_id_bias: float = 5.0        # attention bias = same_instance * sigmoid(logit) * max_id_bias
    biased_interaction: bool = True
    multi_agent: bool = False       # MA model: decoder.new_mode_embed and the consistency module
    layer_norm_eps: float = 1e-5
    batch_norm_eps: float = 1e-5

    @property
    def mlp_hidden(self) -> int:
        return int(self.embed_dim * self.mlp_ratio)

    @property
    def uses_speed(self) -> bool:
        """AV2 feeds the speed difference; AV1 and nuScenes do not (h_proj input 4)."""
        return self.history_features == 5

    @property
    def nerf_dim(self) -> int:
        return self.pose_dim * 2 * self.nerf_frequencies

    def with_(self, **changes) -> "SharpConfig":
        return replace(self, **changes)


AV2 = SharpConfig()
"""Argoverse 2 single-agent preset (conf/model/Sharp_av2.yaml)."""

AV2_MA = AV2.with_(multi_agent=True)
"""Argoverse 2 multi-agent preset (conf/model/Sharp_ma.yaml = Sharp_av2.yaml + ma)."""
