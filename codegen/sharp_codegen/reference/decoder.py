"""Multimodal decoder: K learned mode queries read the encoded scene.

Each of the 3 rounds: cross-attention of the mode queries to all scene tokens
(`lane_blks`), then, when a target-centric context exists, each mode query
attends to its own target set (`target_blks`). Heads: `loc` -> K trajectories of
T_f (x, y) points, `pi` -> K logits (softmax gives the probabilities).

Multi-agent model: a second set of queries, `new_mode_embed`, for the rows of a
scene that are not its reference agent (those rows are trained to predict
"other" agents, so they start from their own learned modes).
"""
from typing import List, Optional, Tuple

import torch
import torch.nn as nn

from .blocks import CrossAttentionBlock


class MultimodalDecoder(nn.Module):
    def __init__(self, dim: int, num_heads: int, mlp_hidden: int, depth: int, num_modes: int,
                 future_steps: int, use_target_context: bool = True, multi_agent: bool = False):
        super().__init__()
        self.num_modes = num_modes
        self.future_steps = future_steps
        self.lane_blks = nn.ModuleList(CrossAttentionBlock(dim, num_heads, mlp_hidden) for _ in range(depth))
        if use_target_context:
            self.target_blks = nn.ModuleList(CrossAttentionBlock(dim, num_heads, mlp_hidden) for _ in range(depth))
        self.pi = nn.Sequential(nn.Linear(dim, 2 * dim), nn.ReLU(), nn.Linear(2 * dim, 1))
        self.loc = nn.Sequential(nn.Linear(dim, 2 * dim), nn.ReLU(), nn.Linear(2 * dim, 2 * future_steps))
        self.mode_embed = nn.Embedding(num_modes, dim)
        if multi_agent:
            self.new_mode_embed = nn.Embedding(num_modes, dim)

    def forward(
        self,
        scene: torch.Tensor,                       # [B, S, D] encoded scene (after norm)
        scene_padding: torch.Tensor,               # [B, S] bool, True = padding
        target: Optional[torch.Tensor] = None,     # [B, K, St, D] target-centric sets
        target_padding: Optional[torch.Tensor] = None,  # [B, K, St] bool, True = not in the set
        new_modes: Optional[torch.Tensor] = None,       # [B] bool, True = start from new_mode_embed (MA)
    ) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor, List[torch.Tensor]]:
        B, D = scene.shape[0], scene.shape[-1]
        K = self.num_modes
        q = self.mode_embed.weight.unsqueeze(0).expand(B, K, D)
        if new_modes is not None:
            q = torch.where(new_modes.view(B, 1, 1), self.new_mode_embed.weight.unsqueeze(0).expand(B, K, D), q)
        rounds = []
        for i, blk in enumerate(self.lane_blks):
            q = blk(q, scene, key_padding_mask=scene_padding)
            if target is not None:
                St = target.shape[2]
                q = self.target_blks[i](q.reshape(B * K, 1, D), target.reshape(B * K, St, D),
                                        key_padding_mask=target_padding.reshape(B * K, St)).view(B, K, D)
            rounds.append(q)
        loc = self.loc(q).view(B, K, self.future_steps, 2)
        pi = self.pi(q).squeeze(-1)
        y_hat = torch.cat([loc, torch.zeros_like(loc)], dim=-1)   # [B, K, T_f, 4]: x, y and two zeros
        return y_hat, pi, q, rounds
