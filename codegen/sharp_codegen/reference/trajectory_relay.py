"""Trajectory relay: the current mode features attend to the previous step's
mode features, and a correction of the predicted (x, y) is added.

Only when memory exists. Both trajectory sets (current predictions and previous
predictions re-projected into the current frame) are embedded by the same
`traj_embed` (flattened [x0, y0, x1, y1, ...]); `pi` is not changed.
Weights are top-level official keys (`traj_embed`, `traj_interact`,
`stream_loc`), hence a function.
"""
from typing import Tuple

import torch
import torch.nn as nn

from .interaction import InteractionModule


def relay_trajectories(
    modes: torch.Tensor,            # [B, K, D] decoder mode features
    y_hat: torch.Tensor,            # [B, K, T_f, 4] decoder predictions
    memory_modes: torch.Tensor,     # [B, K, D]
    previous: torch.Tensor,         # [B, K, T_f, 2] previous predictions in the current frame
    memory_pose: torch.Tensor,      # [B, 4]
    traj_embed: nn.Module,
    traj_interact: InteractionModule,
    stream_loc: nn.Module,
) -> Tuple[torch.Tensor, torch.Tensor]:
    B, K, T, _ = y_hat.shape
    current_add = traj_embed(y_hat[..., :2].reshape(B, K, 2 * T))
    memory_add = traj_embed(previous.reshape(B, K, 2 * T))
    modes = traj_interact(modes, memory_modes, torch.zeros_like(memory_pose), memory_pose,
                          current_add=current_add, memory_add=memory_add)
    correction = stream_loc(modes).view(B, K, T, 2)
    y_hat = torch.cat([y_hat[..., :2] + correction, y_hat[..., 2:]], dim=-1)
    return modes, y_hat
