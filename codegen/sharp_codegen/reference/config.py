"""Hyper-parameters of one SHARP preset.

The official code spreads these over constructor arguments and constants
(`dm == "av2"` switches, hard-coded depths, `target_offset`, `max_distance`);
collecting them in one frozen dataclass lets other presets (AV1, nuScenes) be
added later without touching the modules.
"""
from dataclasses import dataclass, replace


@dataclass(frozen=True)
class SharpConfig:
    preset: str = "av2"             # blob preset key: av2, av1, nus or custom
    embed_dim: int = 128            # D
    num_modes: int = 6              # K
    future_steps: int = 100         # T_f
    history_steps: int = 10         # T_h (steps per history window; fixed by the data, not a weight shape)
    lane_points: int = 20           # points per lane centerline (data; AV1: 10)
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

    def blob_config(self) -> dict:
        """The blob's config keys (layout.CONFIG_KEYS) of this configuration."""
        return {
            "preset": self.preset, "embed_dim": self.embed_dim, "num_heads": self.num_heads,
            "mlp_hidden": self.mlp_hidden, "num_modes": self.num_modes, "future_steps": self.future_steps,
            "history_steps": self.history_steps, "actor_types": self.num_actor_types,
            "hist_features": self.history_features, "pose_features": self.nerf_dim,
            "lane_points": self.lane_points, "encoder_depth": self.encoder_depth,
            "decoder_depth": self.decoder_depth, "target_depth": self.target_blocks,
            "interaction_depth": self.interaction_blocks, "target_offset": self.target_offset,
            "biased_interaction": int(self.biased_interaction), "multi_agent": int(self.multi_agent),
            "frame_rate": self.frame_rate, "radius": self.radius,
        }


def from_blob_config(c: dict) -> SharpConfig:
    """The SharpConfig of a blob configuration (layout.CONFIG_KEYS values)."""
    if int(c["pose_features"]) != 48:
        raise ValueError("pose_features must be 48 (NeRF of 4 values, 6 frequencies)")
    if int(c["mlp_hidden"]) % int(c["embed_dim"]) != 0:
        raise ValueError("mlp_hidden must be a multiple of embed_dim (mlp_ratio)")
    return SharpConfig(
        preset=str(c["preset"]), embed_dim=int(c["embed_dim"]), num_heads=int(c["num_heads"]),
        mlp_ratio=int(c["mlp_hidden"]) / int(c["embed_dim"]), num_modes=int(c["num_modes"]),
        future_steps=int(c["future_steps"]), history_steps=int(c["history_steps"]),
        num_actor_types=int(c["actor_types"]), history_features=int(c["hist_features"]),
        lane_points=int(c["lane_points"]), encoder_depth=int(c["encoder_depth"]),
        decoder_depth=int(c["decoder_depth"]), target_blocks=int(c["target_depth"]),
        interaction_blocks=int(c["interaction_depth"]), target_offset=int(c["target_offset"]),
        biased_interaction=bool(int(c["biased_interaction"])), multi_agent=bool(int(c["multi_agent"])),
        frame_rate=float(c["frame_rate"]), radius=float(c["radius"]))


AV2 = SharpConfig()
"""Argoverse 2 single-agent preset (conf/model/Sharp_av2.yaml)."""

AV2_MA = AV2.with_(multi_agent=True)
"""Argoverse 2 multi-agent preset (conf/model/Sharp_ma.yaml = Sharp_av2.yaml + ma)."""

AV1 = AV2.with_(preset="av1", future_steps=45, history_steps=5, lane_points=10, history_features=4,
                target_offset=29)
"""Argoverse 1 preset (conf/model/Sharp_av1.yaml, dm = av1; av1_stream.yaml: 5 steps, 10-point lanes)."""

NUS = AV2.with_(preset="nus", num_modes=5, future_steps=16, history_steps=2, num_actor_types=7,
                history_features=4, target_offset=11, frame_rate=0.5, radius=100.0)
"""nuScenes preset (conf/model/Sharp_nus.yaml, dm = nus; nus_stream.yaml: 2 steps at 2 Hz, 100 m)."""

PRESETS = {"av2": AV2, "av1": AV1, "nus": NUS}
"""The official single-agent presets by blob preset name."""


def custom(dataset: SharpConfig = AV2, **sizes) -> SharpConfig:
    """Another network (sizes: embed_dim, num_heads, num_modes, depths, mlp_ratio...) over the data of
    an official preset; its blob preset is "custom". As CustomModel<Dataset, ...> in engine_config.h."""
    return dataset.with_(preset="custom", **sizes)


CUSTOM_SMALL = custom(AV2, embed_dim=64, num_heads=4, num_modes=4, encoder_depth=2, decoder_depth=2,
                      target_blocks=1, interaction_blocks=1)
"""The non-official size set the tests use: D = 64, 4 heads, K = 4, fewer layers, over AV2 data."""
