"""Global consistency module of multi-agent SHARP: K joint "worlds" per scene.

Written from the official `GlobalConsistencyModule` behaviour (eval mode), with
its state-dict layout (`actor_type_embed`, `pos_embed`, `blocks1`, `blocks2`,
`norm`, `loc`, `pi`), so official `consitency_module.*` weights load strictly.

Input: the single-agent results of the N rows of each of B scenes, row 0 the
reference agent. Per scene b:
  1. position of each row relative to row 0 in the WORLD frame (not rotated),
     heading difference wrapped with the floor modulo; `pos_embed([dx, dy, cos, sin])`;
  2. type token: row 0 -> actor_type_embed[0]; row n >= 1 -> [2] ("standing")
     if any of its K single-agent endpoints (step T_f, norm over all 4 y_hat
     channels, own frame) is within 1 m, else [1];
  3. tokens = x_mode + pos_embed + type token, per (row, mode);
  4. blocks1: all valid (row, mode) tokens form ONE sequence, no mask. In the
     official code that sequence spans every scene of the batch (scenes batched
     together affect each other); this module reproduces that for B > 1. The
     engine runs one scene per step, i.e. B = 1, where the quirk does not arise;
  5. blocks2: world k = the mode-k tokens of the scene's rows, padded rows masked
     as keys; then `norm` -> x_mode;
  6. y_hat = loc(x_mode): [B, K, N, T_f, 2], a new trajectory per row and world in
     that row's own frame (it replaces, not corrects, the single-agent one);
  7. pi: mean of x_mode over the valid rows that are not standing by the module's
     OWN endpoints (row 0 never standing; a scene with none divides by 1), then
     the `pi` MLP: one logit per world.
Dropout and DropPath are identities in eval mode and left out.
"""
import math
from typing import Dict, List

import torch
import torch.nn as nn

from .blocks import SelfAttentionBlock
from .config import AV2, SharpConfig

STANDING_RADIUS = 1.0   # metres: endpoint closer than this to the row's own origin = "standing"
CONSISTENCY_DEPTH = 3   # blocks1 and blocks2 each
HEAD_HIDDEN = 256       # first hidden width of the loc and pi MLPs


def _head(dim: int, out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(dim, HEAD_HIDDEN), nn.ReLU(), nn.Linear(HEAD_HIDDEN, dim), nn.ReLU(),
                         nn.Linear(dim, out))


def standing_rows(endpoints: torch.Tensor) -> torch.Tensor:
    """[B, N, K, C] endpoints in each row's frame -> [B, N] bool: any mode within 1 m; row 0 never."""
    near = (torch.linalg.vector_norm(endpoints[:, 1:], dim=-1) < STANDING_RADIUS).any(dim=-1)
    return torch.cat([torch.zeros_like(near[:, :1]), near], dim=1)


class ConsistencyModule(nn.Module):
    def __init__(self, config: SharpConfig = AV2):
        super().__init__()
        c = self.config = config
        D, H, F = c.embed_dim, c.num_heads, c.mlp_hidden
        # Direct parameters come first in a state dict, as `actor_type_embed` does officially.
        self.actor_type_embed = nn.Parameter(torch.zeros(3, D))   # reference row, moving, standing
        self.pos_embed = nn.Sequential(nn.Linear(4, D), nn.GELU(), nn.Linear(D, D))
        self.blocks1 = nn.ModuleList(SelfAttentionBlock(D, H, F) for _ in range(CONSISTENCY_DEPTH))
        self.blocks2 = nn.ModuleList(SelfAttentionBlock(D, H, F) for _ in range(CONSISTENCY_DEPTH))
        self.norm = nn.LayerNorm(D, eps=c.layer_norm_eps)
        self.loc = _head(D, 2 * c.future_steps)
        self.pi = _head(D, 1)
        self.eval()

    def forward(self, x_modes: torch.Tensor, origins: torch.Tensor, thetas: torch.Tensor,
                y_hats: torch.Tensor, valid: torch.Tensor, intermediates: bool = False) -> Dict[str, object]:
        """x_modes [B,N,K,D] (rows' mode features after the relay), origins [B,N,2] world,
        thetas [B,N], y_hats [B,N,K,T_f,4] rows' single-agent predictions, valid [B,N] bool.

        Returns y_hat [B,K,N,T_f,2], pi [B,K] logits, x_mode [B,K,N,D] (after norm) and,
        with `intermediates`, `inter`:
          pos_embed [B,N,D]   standing_sa [B,N]   type_tokens [B,N,D]   tokens [B,N,K,D]
          blocks1: list of [B,N,K,D] per block (0 for invalid rows)
          blocks2: list of [B,K,N,D] per block   x_mode [B,K,N,D]   standing_own [B,N]
          pooled [B,K,D]
        """
        B, N, K, D = x_modes.shape
        inter: Dict[str, object] = {}

        d_xy = origins - origins[:, :1]                                    # world frame, not rotated
        d_theta = (thetas - thetas[:, :1] + math.pi) % (2 * math.pi) - math.pi
        pos = self.pos_embed(torch.cat([d_xy, torch.cos(d_theta)[..., None], torch.sin(d_theta)[..., None]], -1))

        standing_sa = standing_rows(y_hats[:, :, :, -1])                  # 4 channels, 2 of them 0
        type_index = standing_sa.long() + 1
        type_index[:, 0] = 0
        type_tokens = self.actor_type_embed[type_index]                    # [B, N, D]
        x = x_modes + (pos + type_tokens).unsqueeze(2)                     # [B, N, K, D]
        inter.update(pos_embed=pos, standing_sa=standing_sa, type_tokens=type_tokens, tokens=x)

        # blocks1: every valid (row, mode) token of the batch is one sequence.
        token_valid = valid.unsqueeze(-1).expand(B, N, K)
        seq = x[token_valid].unsqueeze(0)                                  # [1, V*K, D]
        blocks1: List[torch.Tensor] = []
        for blk in self.blocks1:
            seq = blk(seq)
            full = x.new_zeros(B, N, K, D)
            full[token_valid] = seq[0]
            blocks1.append(full)
        x = blocks1[-1]
        inter["blocks1"] = blocks1

        # blocks2: per world, over the scene's rows.
        x = x.permute(0, 2, 1, 3).reshape(B * K, N, D)
        pad = ~valid.unsqueeze(1).expand(B, K, N).reshape(B * K, N)
        blocks2: List[torch.Tensor] = []
        for blk in self.blocks2:
            x = blk(x, key_padding_mask=pad)
            blocks2.append(x.view(B, K, N, D))
        x = self.norm(x).view(B, K, N, D)
        inter["blocks2"] = blocks2
        inter["x_mode"] = x

        y_hat = self.loc(x).view(B, K, N, self.config.future_steps, 2)
        standing_own = standing_rows(y_hat[:, :, :, -1].permute(0, 2, 1, 3))
        counted = (valid & ~standing_own).unsqueeze(1).unsqueeze(-1).expand(B, K, N, 1)
        pooled = (x * counted).sum(dim=2) / counted.sum(dim=2).clamp(min=1)
        pi = self.pi(pooled).view(B, K)
        inter.update(standing_own=standing_own, pooled=pooled)

        out = {"y_hat": y_hat, "pi": pi, "x_mode": x}
        if intermediates:
            out["inter"] = inter
        return out
