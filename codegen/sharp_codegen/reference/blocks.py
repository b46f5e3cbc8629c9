"""Pre-norm transformer blocks used throughout SHARP.

Three variants, differing only in where keys/values come from and where the
residual starts (eval mode: dropout and DropPath are identities, so they are
left out):

* `SelfAttentionBlock`   x + attn(n1(x)) then + mlp(n2(.))   agent encoder, scene
                         encoder, target-centric blocks.
* `CrossAttentionBlock`  the decoder's `forward_custom`: queries n1(q), keys
                         normk(c), values normkv(c), and the residual starts from
                         the *normalized* query n1(q), not from q.
* `InterBlock`           context streamer / trajectory relay: queries and memory
                         share `norm1`; optional same-instance attention bias with
                         a learned strength `id_bias_logit`.
"""
from typing import Optional

import torch
import torch.nn as nn
import torch.nn.functional as F

from .attention import MultiheadAttention


class FeedForward(nn.Module):
    """fc1 -> exact (erf) GELU -> fc2; keys `mlp.fc1.*`, `mlp.fc2.*`."""

    def __init__(self, dim: int, hidden: int):
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.fc2 = nn.Linear(hidden, dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc2(F.gelu(self.fc1(x)))


class SelfAttentionBlock(nn.Module):
    def __init__(self, dim: int, num_heads: int, mlp_hidden: int):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim)
        self.attn = MultiheadAttention(dim, num_heads)
        self.norm2 = nn.LayerNorm(dim)
        self.mlp = FeedForward(dim, mlp_hidden)

    def forward(self, x: torch.Tensor, key_padding_mask: Optional[torch.Tensor] = None) -> torch.Tensor:
        h = self.norm1(x)
        x = x + self.attn(h, h, h, key_padding_mask=key_padding_mask)
        return x + self.mlp(self.norm2(x))


class CrossAttentionBlock(nn.Module):
    def __init__(self, dim: int, num_heads: int, mlp_hidden: int):
        super().__init__()
        # Registration order = official state-dict order: normkv, normk, norm1, attn, norm2, mlp.
        self.normkv = nn.LayerNorm(dim)
        self.normk = nn.LayerNorm(dim)
        self.norm1 = nn.LayerNorm(dim)
        self.attn = MultiheadAttention(dim, num_heads)
        self.norm2 = nn.LayerNorm(dim)
        self.mlp = FeedForward(dim, mlp_hidden)

    def forward(self, query: torch.Tensor, context: torch.Tensor,
                key_padding_mask: Optional[torch.Tensor] = None) -> torch.Tensor:
        q = self.norm1(query)
        x = q + self.attn(q, self.normk(context), self.normkv(context), key_padding_mask=key_padding_mask)
        return x + self.mlp(self.norm2(x))


class InterBlock(nn.Module):
    def __init__(self, dim: int, num_heads: int, mlp_hidden: int, with_id_bias: bool, max_id_bias: float = 5.0):
        super().__init__()
        if with_id_bias:
            self.id_bias_logit = nn.Parameter(torch.tensor(0.0))
        self.with_id_bias = with_id_bias
        self.max_id_bias = max_id_bias
        self.norm1 = nn.LayerNorm(dim)
        self.attn = MultiheadAttention(dim, num_heads)
        self.norm2 = nn.LayerNorm(dim)
        self.mlp = FeedForward(dim, mlp_hidden)

    def forward(self, x: torch.Tensor, memory: torch.Tensor,
                key_padding_mask: Optional[torch.Tensor] = None,
                same_instance: Optional[torch.Tensor] = None) -> torch.Tensor:
        """same_instance: [B, Lq, Lk] bool, True where query and memory token carry the same id."""
        bias = None
        if same_instance is not None:
            if not self.with_id_bias:
                raise ValueError("same_instance given to an InterBlock without id_bias_logit")
            bias = same_instance.to(x.dtype) * (torch.sigmoid(self.id_bias_logit) * self.max_id_bias)
        h = self.norm1(x)
        kv = self.norm1(memory)
        x = x + self.attn(h, kv, kv, key_padding_mask=key_padding_mask, attn_bias=bias)
        return x + self.mlp(self.norm2(x))
