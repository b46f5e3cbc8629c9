"""Agent history encoder: per-agent temporal self-attention, then max over time.

Its weights are top-level keys of the official model (`h_proj`, `h_embed.*`),
so this module is a function over those layers rather than an nn.Module.
"""
from typing import Sequence

import torch
import torch.nn as nn


def history_features(batch: dict, uses_speed: bool) -> torch.Tensor:
    """[B, N, T_h, F]: [dx, dy, (dspeed,) valid, t] with t = 0..T_h-1 appended here, as in the model."""
    valid = batch["x_valid_mask"]
    parts = [batch["x_positions_diff"]]
    if uses_speed:
        parts.append(batch["x_velocity_diff"][..., None])
    parts.append(valid[..., None].to(batch["x_positions_diff"].dtype))
    feat = torch.cat(parts, dim=-1)
    B, N, T, _ = feat.shape
    t = torch.arange(T, dtype=feat.dtype, device=feat.device).view(1, 1, T, 1).expand(B, N, T, 1)
    return torch.cat([feat, t], dim=-1)


def encode_agents(batch: dict, h_proj: nn.Linear, h_embed: Sequence[nn.Module], uses_speed: bool) -> torch.Tensor:
    """[B, N, D]. Only agents with any valid step (x_key_valid_mask) are encoded, the rest stay 0.

    Attention masks invalid steps as keys, but the max over time still includes
    the outputs at invalid steps (they are queries like any other), and there is
    no LayerNorm after the last block.
    """
    feat = history_features(batch, uses_speed)
    B, N, T, F = feat.shape
    encoded = batch["x_key_valid_mask"]                        # [B, N]
    x = h_proj(feat[encoded])                                  # [n, T, D]
    pad = ~batch["x_valid_mask"][encoded]                      # [n, T]
    for blk in h_embed:
        x = blk(x, key_padding_mask=pad)
    x = x.max(dim=1).values                                    # [n, D]
    out = x.new_zeros(B, N, x.shape[-1])
    out[encoded] = x
    return out
