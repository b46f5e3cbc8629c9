"""Frame arithmetic shared by the target-centric encoder, the context streamer
and the trajectory relay.

Every expression keeps the official float32 evaluation order on purpose: the
relay index is a float32 division truncated to an integer, so changing the
order could move it by one step.
"""
import math

import torch


def rotation_matrix(theta: torch.Tensor) -> torch.Tensor:
    """[B] -> [B, 2, 2] = [[cos, -sin], [sin, cos]]; row vectors: local = world @ R."""
    c, s = theta.cos(), theta.sin()
    rot = theta.new_zeros(theta.shape[0], 2, 2)
    rot[:, 0, 0] = c
    rot[:, 0, 1] = -s
    rot[:, 1, 0] = s
    rot[:, 1, 1] = c
    return rot


def wrap_angle(angle: torch.Tensor) -> torch.Tensor:
    """Wrap to [-pi, pi) with a *floor* modulo (Python/torch `%`, not C `fmod`)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def relay_index(timestamp: torch.Tensor, memory_timestamp: torch.Tensor, frame_rate: float) -> torch.Tensor:
    """Index of the previous prediction that corresponds to "now".

    `int((t - t_mem) / frame_rate) - 1` evaluated in float32 and truncated,
    clamped at 0: 9 for 1 s steps at 10 Hz.
    """
    idx = ((timestamp - memory_timestamp) / frame_rate).long() - 1
    return idx.clamp(min=0)


def reproject_previous_predictions(glo_y_hat: torch.Tensor, index: torch.Tensor, rot: torch.Tensor) -> torch.Tensor:
    """Move the previous step's predictions into the current frame, per mode.

    glo_y_hat [B, K, T, 2] is world-oriented and relative to the previous origin.
    Each mode's own point at `index` becomes the origin (not the observed current
    position), then the current rotation is applied: [B, K, T, 2].
    """
    B, K, T, _ = glo_y_hat.shape
    anchor = glo_y_hat[torch.arange(B), :, index].unsqueeze(2)          # [B, K, 1, 2]
    shifted = (glo_y_hat - anchor).reshape(B, K * T, 2)
    return torch.bmm(shifted, rot).reshape(B, K, T, 2)


def world_oriented(y_hat_xy: torch.Tensor, rot: torch.Tensor) -> torch.Tensor:
    """Predictions in the current frame -> world orientation (still relative to the
    current origin), as stored in memory. The official code multiplies by
    `torch.inverse(rot)` rather than its transpose; kept for bit fidelity."""
    B, K, T, _ = y_hat_xy.shape
    return torch.bmm(y_hat_xy.reshape(B, K * T, 2), torch.inverse(rot)).reshape(B, K, T, 2)


def nerf_encoding(pose: torch.Tensor, num_frequencies: int) -> torch.Tensor:
    """[..., P] -> [..., 2 * P * F]: for f = 2^0..2^(F-1): sin(f * pose) (all P), then cos(f * pose).

    Note nerf(0) = [0]*P, [1]*P, ... is not zero: the all-zero current pose still modulates.
    """
    freqs = 2.0 ** torch.linspace(0.0, num_frequencies - 1, num_frequencies, dtype=pose.dtype, device=pose.device)
    parts = []
    for f in freqs:
        parts.append(torch.sin(pose * f))
        parts.append(torch.cos(pose * f))
    return torch.cat(parts, dim=-1)
