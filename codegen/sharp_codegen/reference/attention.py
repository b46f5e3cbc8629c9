"""Multi-head attention with a key padding mask and an additive bias.

Holds exactly the parameters of `torch.nn.MultiheadAttention(dim, heads,
batch_first=True)` (packed `in_proj_weight`/`in_proj_bias`, `out_proj`), so the
official keys load, but writes the computation out: this is the formula the C++
port implements. `qkv_bias=False` in the official config only means "no extra
bias_k/bias_v tokens"; the in-projection bias exists and is used.
"""
import math
from typing import Optional

import torch
import torch.nn as nn
import torch.nn.functional as F


class MultiheadAttention(nn.Module):
    def __init__(self, dim: int, num_heads: int):
        super().__init__()
        if dim % num_heads:
            raise ValueError(f"dim {dim} is not divisible by num_heads {num_heads}")
        self.dim = dim
        self.num_heads = num_heads
        self.in_proj_weight = nn.Parameter(torch.empty(3 * dim, dim))
        self.in_proj_bias = nn.Parameter(torch.empty(3 * dim))
        self.out_proj = nn.Linear(dim, dim)
        # torch's default initialisation (checkpoints overwrite it); only so that a fresh module is finite
        nn.init.xavier_uniform_(self.in_proj_weight)
        nn.init.zeros_(self.in_proj_bias)
        nn.init.zeros_(self.out_proj.bias)

    def forward(
        self,
        query: torch.Tensor,                       # [B, Lq, D]
        key: torch.Tensor,                         # [B, Lk, D]
        value: torch.Tensor,                       # [B, Lk, D]
        key_padding_mask: Optional[torch.Tensor] = None,  # [B, Lk] bool, True = ignore this key
        attn_bias: Optional[torch.Tensor] = None,         # [B, Lq, Lk] float, added to every head's logits
    ) -> torch.Tensor:
        B, Lq, D = query.shape
        Lk = key.shape[1]
        H, hd = self.num_heads, D // self.num_heads
        w_q, w_k, w_v = self.in_proj_weight.chunk(3)
        b_q, b_k, b_v = self.in_proj_bias.chunk(3)
        q = F.linear(query, w_q, b_q).view(B, Lq, H, hd).transpose(1, 2)   # [B, H, Lq, hd]
        k = F.linear(key, w_k, b_k).view(B, Lk, H, hd).transpose(1, 2)
        v = F.linear(value, w_v, b_v).view(B, Lk, H, hd).transpose(1, 2)

        logits = torch.matmul(q / math.sqrt(hd), k.transpose(-2, -1))      # [B, H, Lq, Lk]
        if attn_bias is not None:
            logits = logits + attn_bias.unsqueeze(1)
        if key_padding_mask is not None:
            logits = logits.masked_fill(key_padding_mask[:, None, None, :], float("-inf"))
        weights = torch.softmax(logits, dim=-1)
        out = torch.matmul(weights, v).transpose(1, 2).reshape(B, Lq, D)
        return self.out_proj(out)
