"""Target-centric context: for each mode, the scene tokens around the endpoint
that the previous step predicted for it.

Only when memory exists. Weights are top-level official keys
(`target_pos_embed`, `target_blocks`, `target_norm`, `target_center_embed`),
hence a function over those layers.

The official code compresses each (row, mode) set to its members, pads the sets
to a common length and masks the padding. Here the blocks run on all tokens with
the out-of-set ones masked as keys: every in-set token sees the same keys, so
the result is the same (up to float summation order), and a fixed-size port can
do the same. `compress_target_sets` rebuilds the official compressed layout for
comparisons.
"""
from dataclasses import dataclass
from typing import Sequence

import torch
import torch.nn as nn
from torch.nn.utils.rnn import pad_sequence


@dataclass
class TargetContext:
    features: torch.Tensor   # [B, K, S, D]; 0 for tokens outside the set
    outside: torch.Tensor    # [B, K, S] bool; True = not in the set (key padding mask)
    endpoint: torch.Tensor   # [B, K, 2] endpoint in the current frame


def target_centric_context(
    tokens: torch.Tensor,          # [B, S, D] scene tokens with type embedding, WITHOUT pos_embed
    valid: torch.Tensor,           # [B, S] token is real (not padding)
    centers: torch.Tensor,         # [B, S, 2] token positions, current frame
    angles: torch.Tensor,          # [B, S] token headings, current frame
    previous: torch.Tensor,        # [B, K, T_f, 2] previous predictions re-projected into the current frame
    target_pos_embed: nn.Module,
    target_blocks: Sequence[nn.Module],
    target_norm: nn.LayerNorm,
    target_center_embed: nn.Module,
    target_offset: int,
    heading_lag: int,
    max_distance: float,
) -> TargetContext:
    B, S, D = tokens.shape
    K = previous.shape[1]
    endpoint = previous[:, :, target_offset]                                   # [B, K, 2]
    before = previous[:, :, target_offset - heading_lag]
    heading = torch.atan2(endpoint[..., 1] - before[..., 1], endpoint[..., 0] - before[..., 0])

    # Positions are translated (not rotated) into the endpoint frame; angles are relative.
    rel = centers.unsqueeze(1) - endpoint.unsqueeze(2)                        # [B, K, S, 2]
    rel_angle = angles.unsqueeze(1) - heading.unsqueeze(2)                    # [B, K, S]
    geo = torch.cat([rel, torch.cos(rel_angle)[..., None], torch.sin(rel_angle)[..., None]], dim=-1)
    x = tokens.unsqueeze(1) + target_pos_embed(geo)                           # [B, K, S, D]

    outside = ~valid.unsqueeze(1).expand(B, K, S) | (torch.linalg.vector_norm(rel, dim=-1) > max_distance)
    outside = outside.clone()
    outside[:, :, 0] = False          # the focal agent is always in the set
    x = x.clone()
    x[:, 0] = 0                       # official quirk `target_encoder[:, 0] = 0`: indexes the MODE axis,
                                      # so mode 0's whole set enters the blocks as zeros
    x = x.reshape(B * K, S, D)
    pad = outside.reshape(B * K, S)
    for blk in target_blocks:
        x = blk(x, key_padding_mask=pad)
    x = target_norm(x) + target_center_embed(endpoint).reshape(B * K, 1, D)
    x = x.masked_fill(pad.unsqueeze(-1), 0.0)
    return TargetContext(x.view(B, K, S, D), outside, endpoint)


def compress_target_sets(ctx: TargetContext):
    """Official layout: [B*K, L_max, D] members in token order, zero padded, and the mask (True = padding)."""
    B, K, S, D = ctx.features.shape
    feats = ctx.features.reshape(B * K, S, D)
    inside = ~ctx.outside.reshape(B * K, S)
    seqs = [feats[i][inside[i]] for i in range(B * K)]
    masks = [torch.zeros(len(s), dtype=torch.bool, device=feats.device) for s in seqs]
    return (pad_sequence(seqs, batch_first=True),
            pad_sequence(masks, batch_first=True, padding_value=True))
