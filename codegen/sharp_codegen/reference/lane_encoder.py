"""Lane encoder: a mini-PointNet over the 20 points of each lane segment.

Keys `lane_embed.first_conv.{0,1,3}` / `second_conv.{0,1,3}` (Conv1d k=1,
BatchNorm1d, ReLU, Conv1d). Written as point-wise linear maps with BatchNorm
in inference form (running statistics), which is what a port folds into the
preceding conv.
"""
import torch
import torch.nn as nn
import torch.nn.functional as F


def _pointwise(conv: nn.Conv1d, x: torch.Tensor) -> torch.Tensor:
    """Conv1d with kernel 1 on a [..., P, C_in] tensor."""
    return F.linear(x, conv.weight[..., 0], conv.bias)


def _batch_norm_eval(bn: nn.BatchNorm1d, x: torch.Tensor) -> torch.Tensor:
    return (x - bn.running_mean) / torch.sqrt(bn.running_var + bn.eps) * bn.weight + bn.bias


class LaneEncoder(nn.Module):
    def __init__(self, in_features: int, dim: int, eps: float = 1e-5):
        super().__init__()
        self.first_conv = nn.Sequential(
            nn.Conv1d(in_features, 128, 1), nn.BatchNorm1d(128, eps=eps), nn.ReLU(), nn.Conv1d(128, 256, 1))
        self.second_conv = nn.Sequential(
            nn.Conv1d(512, 256, 1), nn.BatchNorm1d(256, eps=eps), nn.ReLU(), nn.Conv1d(256, dim, 1))

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """points [L, P, 3] -> [L, D]."""
        c0, bn0, _, c1 = self.first_conv
        h = _pointwise(c1, torch.relu(_batch_norm_eval(bn0, _pointwise(c0, points))))    # [L, P, 256]
        glob = h.max(dim=1, keepdim=True).values.expand_as(h)
        h = torch.cat([glob, h], dim=-1)                                                  # [global, per-point]
        c0, bn0, _, c1 = self.second_conv
        h = _pointwise(c1, torch.relu(_batch_norm_eval(bn0, _pointwise(c0, h))))          # [L, P, D]
        return h.max(dim=1).values


def lane_point_features(batch: dict) -> torch.Tensor:
    """[B, M, P, 3] = [lane_positions - lane_center, valid].

    Invalid points were zeroed by the preprocessing, so they become -center here;
    they are not masked from either max.
    """
    rel = batch["lane_positions"] - batch["lane_centers"].unsqueeze(-2)
    return torch.cat([rel, batch["lane_valid_mask"][..., None].to(rel.dtype)], dim=-1)


def encode_lanes(batch: dict, lane_embed: LaneEncoder) -> torch.Tensor:
    feat = lane_point_features(batch)
    B, M, P, C = feat.shape
    return lane_embed(feat.reshape(B * M, P, C)).view(B, M, -1)
