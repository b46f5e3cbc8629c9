"""SHARP (AV2 single-agent) as one eval-mode module over a stream of steps.

`SharpReference.state_dict()` equals the official `src.model.sharp.Sharp`
state dict key for key (in the same order), shape for shape, dtype for dtype;
the training-only dual branch is left out (its outputs are discarded at
inference). One call = one step:

    out = model(batch, memory)          # memory None at the first step
    memory = out["memory"]

Order of the step (paper terms): agent encoder, lane encoder, type embedding,
[target-centric context], + pos_embed, instance-aware context streamer, scene
encoder, multimodal decoder, auxiliary predictor of the other agents,
[trajectory relay], memory write-back. Bracketed stages need memory.
"""
from typing import Dict, Optional

import torch
import torch.nn as nn

from .agent_encoder import encode_agents
from .blocks import SelfAttentionBlock
from .config import AV2, SharpConfig
from .context_streamer import stream_context, token_ids
from .decoder import MultimodalDecoder
from .geometry import relay_index, reproject_previous_predictions, rotation_matrix, world_oriented, wrap_angle
from .interaction import InteractionModule
from .lane_encoder import LaneEncoder, encode_lanes
from .target_centric import compress_target_sets, target_centric_context
from .trajectory_relay import relay_trajectories

MEMORY_KEYS = ("x_encoder", "x_mode", "glo_y_hat", "x_mask", "x_type_mask", "origin", "theta",
               "timestamp", "rot_mat", "ids_query", "cache_ids")
"""Keys of the official memory_dict, in its order."""

BATCH_KEYS = ("x_positions_diff", "x_velocity_diff", "x_valid_mask", "x_key_valid_mask", "x_attr",
              "x_centers", "x_angles", "lane_positions", "lane_centers", "lane_angles", "lane_valid_mask",
              "lane_key_valid_mask", "agent_ids", "lane_ids", "origin", "theta", "timestamp")
"""Batch keys the model reads (official collate_fn names)."""


def not_first_in_scene(bs_indices) -> torch.Tensor:
    """[R] bool: True for every row that is not the first row of its scene (official bs_indices.index(b))."""
    idx = [int(b) for b in bs_indices]
    seen, out = set(), []
    for b in idx:
        out.append(b in seen)
        seen.add(b)
    return torch.tensor(out, dtype=torch.bool)


def _mlp(d_in: int, d_hidden: int, d_out: int, act: nn.Module) -> nn.Sequential:
    return nn.Sequential(nn.Linear(d_in, d_hidden), act, nn.Linear(d_hidden, d_out))


class SharpReference(nn.Module):
    def __init__(self, config: SharpConfig = AV2):
        super().__init__()
        c = self.config = config
        D, H, F = c.embed_dim, c.num_heads, c.mlp_hidden
        # Registration order reproduces the official state-dict order.
        self.actor_type_embed = nn.Parameter(torch.zeros(c.num_actor_types, D))
        self.lane_type_embed = nn.Parameter(torch.zeros(1, 1, D))
        self.h_proj = nn.Linear(c.history_features, D)
        self.h_embed = nn.ModuleList(SelfAttentionBlock(D, H, F) for _ in range(c.encoder_depth))
        self.lane_embed = LaneEncoder(c.lane_point_features, D, c.batch_norm_eps)
        self.pos_embed = _mlp(4, D, D, nn.GELU())
        self.blocks = nn.ModuleList(SelfAttentionBlock(D, H, F) for _ in range(c.encoder_depth))
        self.norm = nn.LayerNorm(D, eps=c.layer_norm_eps)
        self.decoder = MultimodalDecoder(D, H, F, c.decoder_depth, c.num_modes, c.future_steps,
                                         multi_agent=c.multi_agent)
        self.dense_predictor = _mlp(D, 256, 2 * c.future_steps, nn.ReLU())
        self.scene_interact = InteractionModule(D, H, F, c.interaction_blocks, c.pose_dim, c.nerf_frequencies,
                                                with_id_bias=c.biased_interaction, max_id_bias=c.max_id_bias)
        self.traj_interact = InteractionModule(D, H, F, c.interaction_blocks, c.pose_dim, c.nerf_frequencies)
        self.stream_loc = nn.Sequential(nn.Linear(D, 256), nn.ReLU(), nn.Linear(256, D), nn.ReLU(),
                                        nn.Linear(D, 2 * c.future_steps))
        self.traj_embed = _mlp(2 * c.future_steps, D, D, nn.GELU())
        self.target_pos_embed = _mlp(4, D, D, nn.GELU())
        self.target_center_embed = _mlp(2, D, D, nn.GELU())
        self.target_blocks = nn.ModuleList(SelfAttentionBlock(D, H, F) for _ in range(c.target_blocks))
        self.target_norm = nn.LayerNorm(D, eps=c.layer_norm_eps)
        self.eval()

    # ------------------------------------------------------------------ step
    def forward(self, batch: Dict[str, torch.Tensor], memory: Optional[Dict[str, torch.Tensor]] = None,
                intermediates: bool = False, new_modes: Optional[torch.Tensor] = None) -> Dict[str, object]:
        """One streaming step.

        Multi-agent model (config.multi_agent): `new_modes` [B] bool says which rows
        start the decoder from `new_mode_embed` (every row but the first of its
        scene). When it is None it follows the official rule from
        `batch["bs_indices"]` (scene index per row; required, as officially).

        Returns y_hat [B,K,T_f,4] (x, y, 0, 0), pi [B,K] logits, y_hat_others
        [B,N-1,T_f,2] and memory (the official memory_dict keys, MEMORY_KEYS).
        With `intermediates=True` also `inter`, per-stage tensors for
        block-by-block checks (S = N + M tokens, agents first):

          agent_encoder [B,N,D]       lane_encoder [B,M,D]      tokens [B,S,D] (+ type embedding)
          pos_embed [B,S,D]           memory_pose [B,4]         tokens_streamed [B,S,D]
          scene_encoder_blocks: list of [B,S,D] per block       scene_encoded [B,S,D] (after norm)
          decoder_rounds: list of [B,K,D] per round             mode_features [B,K,D]
          y_hat_decoder [B,K,T_f,4], pi_decoder [B,K] (before the relay)
          mode_features_relayed [B,K,D] (= mode_features at the first step)
        and, only when memory is given:
          relay_index [B] int64       previous_y_hat [B,K,T_f,2] (previous predictions, current frame)
          target_features [B,K,S,D] (0 outside the set)         target_mask [B,K,S] (True = outside)
          target_compressed [B*K,L,D], target_compressed_mask [B*K,L] (official compressed layout)

        Padding tokens are computed like the official code does (they are queries
        everywhere, keys nowhere), so padded rows of memory x_encoder and of
        y_hat_others hold deterministic but meaningless values.
        A row without any valid lane yields NaN, as in the official code.
        """
        c = self.config
        inter: Dict[str, object] = {}
        B, N = batch["x_key_valid_mask"].shape
        M = batch["lane_key_valid_mask"].shape[1]

        # Encoders and type embedding ---------------------------------------
        agents = encode_agents(batch, self.h_proj, self.h_embed, c.uses_speed)
        lanes = encode_lanes(batch, self.lane_embed)
        inter["agent_encoder"], inter["lane_encoder"] = agents, lanes
        agents = agents + self.actor_type_embed[batch["x_attr"][..., 2].long()]
        lanes = lanes + self.lane_type_embed
        tokens = torch.cat([agents, lanes], dim=1)                                          # [B, S, D]
        valid = torch.cat([batch["x_key_valid_mask"], batch["lane_key_valid_mask"]], dim=1)  # [B, S]
        dev = tokens.device
        is_agent = torch.cat([torch.ones(B, N, dtype=torch.bool, device=dev),
                              torch.zeros(B, M, dtype=torch.bool, device=dev)], dim=1)
        inter["tokens"] = tokens

        centers = torch.cat([batch["x_centers"], batch["lane_centers"]], dim=1)             # [B, S, 2]
        angles = torch.cat([batch["x_angles"][:, :, -1], batch["lane_angles"]], dim=1)      # [B, S]
        pos = self.pos_embed(torch.cat([centers, torch.cos(angles)[..., None], torch.sin(angles)[..., None]], -1))
        inter["pos_embed"] = pos

        rot = rotation_matrix(batch["theta"])
        ids = token_ids(batch)

        # Memory read: previous predictions in this frame, pose of the memory ---
        target = previous = None
        if memory is not None:
            idx = relay_index(batch["timestamp"], memory["timestamp"], c.frame_rate)
            previous = reproject_previous_predictions(memory["glo_y_hat"].float(), idx, rot).float()
            memory_pose = torch.cat([
                (batch["timestamp"] - memory["timestamp"]).unsqueeze(-1),
                wrap_angle(batch["theta"] - memory["theta"]).unsqueeze(-1),
                batch["origin"] - memory["origin"],          # world-frame origin difference
            ], dim=-1).float()
            memory_tokens, memory_valid = memory["x_encoder"], memory["x_mask"]
            memory_is_agent, memory_ids = memory["x_type_mask"], memory["cache_ids"]
            inter["relay_index"], inter["previous_y_hat"] = idx, previous

            target = target_centric_context(
                tokens, valid, centers, angles, previous, self.target_pos_embed, self.target_blocks,
                self.target_norm, self.target_center_embed, c.target_offset, c.target_heading_lag,
                c.max_target_distance)
            inter["target_features"], inter["target_mask"] = target.features, target.outside
            inter["target_compressed"], inter["target_compressed_mask"] = compress_target_sets(target)

        x = tokens + pos   # pos_embed only after the target-centric sets were built

        if memory is None:
            # First step: the memory is the current scene itself, with zero pose.
            memory_pose = x.new_zeros(B, c.pose_dim)
            memory_tokens, memory_valid, memory_is_agent, memory_ids = x, valid, is_agent, ids
        inter["memory_pose"] = memory_pose

        # Instance-aware context streamer -------------------------------------
        x = stream_context(self.scene_interact, x, valid, is_agent, ids, memory_tokens, memory_valid,
                           memory_is_agent, memory_ids, memory_pose, c.biased_interaction)
        inter["tokens_streamed"] = x

        # Scene encoder ----------------------------------------------------
        blocks_out = []
        for blk in self.blocks:
            x = blk(x, key_padding_mask=~valid)
            blocks_out.append(x)
        x = self.norm(x)
        inter["scene_encoder_blocks"], inter["scene_encoded"] = blocks_out, x

        # Decoder and auxiliary predictor ------------------------------------
        if new_modes is not None and not c.multi_agent:
            raise ValueError("new_modes given to a single-agent model (no new_mode_embed)")
        if c.multi_agent and new_modes is None:
            new_modes = not_first_in_scene(batch["bs_indices"]).to(dev)
        y_hat, pi, modes, rounds = self.decoder(
            x, ~valid, None if target is None else target.features, None if target is None else target.outside,
            new_modes=new_modes if c.multi_agent else None)
        inter["decoder_rounds"], inter["mode_features"] = rounds, modes
        inter["y_hat_decoder"], inter["pi_decoder"] = y_hat, pi
        y_hat_others = self.dense_predictor(x[:, 1:N]).view(B, N - 1, c.future_steps, 2)

        # Trajectory relay ------------------------------------------------
        if memory is not None:
            modes, y_hat = relay_trajectories(modes, y_hat, memory["x_mode"], previous, memory_pose,
                                              self.traj_embed, self.traj_interact, self.stream_loc)
        inter["mode_features_relayed"] = modes

        new_memory = {
            "x_encoder": x,
            "x_mode": modes,
            "glo_y_hat": world_oriented(y_hat[..., :2], rot),
            "x_mask": valid,
            "x_type_mask": is_agent,
            "origin": batch["origin"],
            "theta": batch["theta"],
            "timestamp": batch["timestamp"],
            "rot_mat": rot,
            "ids_query": torch.zeros(B, N + M, dtype=torch.long, device=dev),   # unused by the model
            "cache_ids": ids,
        }
        out = {"y_hat": y_hat, "pi": pi, "y_hat_others": y_hat_others, "memory": new_memory}
        if intermediates:
            out["inter"] = inter
        return out

    def run_stream(self, batches, intermediates: bool = False):
        """Run consecutive steps, feeding each step's memory to the next; returns the list of outputs."""
        memory, outs = None, []
        for batch in batches:
            out = self(batch, memory, intermediates=intermediates)
            memory = out["memory"]
            outs.append(out)
        return outs
