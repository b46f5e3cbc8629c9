"""Pose-conditioned interaction between current tokens and memory tokens.

One `InteractionModule` = a motion-aware LayerNorm (MLN) followed by
InterBlocks. It serves both streaming stages: the context streamer
(`scene_interact`) and the trajectory relay (`traj_interact`). The residual
stream starts from the MLN output, not from the raw tokens.
"""
from typing import Optional

import torch
import torch.nn as nn
import torch.nn.functional as F

from .blocks import InterBlock
from .geometry import nerf_encoding


class MLN(nn.Module):
    """LayerNorm without affine, then gamma(c) * x + beta(c) with c = ReLU(Linear(nerf(pose)))."""

    def __init__(self, code_dim: int, dim: int, eps: float = 1e-5):
        super().__init__()
        self.reduce = nn.Sequential(nn.Linear(code_dim, dim), nn.ReLU())
        self.gamma = nn.Linear(dim, dim)
        self.beta = nn.Linear(dim, dim)
        self.eps = eps

    def forward(self, x: torch.Tensor, code: torch.Tensor) -> torch.Tensor:
        """x [B, L, D]; code [B, code_dim] (one pose per batch row, shared by its tokens)."""
        c = self.reduce(code).unsqueeze(1)
        x = F.layer_norm(x, x.shape[-1:], eps=self.eps)
        return self.gamma(c) * x + self.beta(c)


class InteractionModule(nn.Module):
    def __init__(self, dim: int, num_heads: int, mlp_hidden: int, num_blocks: int, pose_dim: int,
                 nerf_frequencies: int, with_id_bias: bool = False, max_id_bias: float = 5.0):
        super().__init__()
        self.nerf_frequencies = nerf_frequencies
        self.mln = MLN(pose_dim * 2 * nerf_frequencies, dim)
        self.inter_blocks = nn.ModuleList(
            InterBlock(dim, num_heads, mlp_hidden, with_id_bias, max_id_bias) for _ in range(num_blocks))

    def forward(
        self,
        current: torch.Tensor,            # [B, Lq, D]
        memory: torch.Tensor,             # [B, Lk, D]
        current_pose: torch.Tensor,       # [B, 4]
        memory_pose: torch.Tensor,        # [B, 4]
        current_add: Optional[torch.Tensor] = None,   # added after the MLN (trajectory embeddings)
        memory_add: Optional[torch.Tensor] = None,
        key_padding_mask: Optional[torch.Tensor] = None,
        same_instance: Optional[torch.Tensor] = None,
    ) -> torch.Tensor:
        x = self.mln(current, nerf_encoding(current_pose, self.nerf_frequencies))
        mem = self.mln(memory, nerf_encoding(memory_pose, self.nerf_frequencies))
        if current_add is not None:
            x = x + current_add
        if memory_add is not None:
            mem = mem + memory_add
        for blk in self.inter_blocks:
            x = blk(x, mem, key_padding_mask=key_padding_mask, same_instance=same_instance)
        return x
