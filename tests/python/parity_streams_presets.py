"""Multi-step model-input streams for the AV1 and nuScenes presets (and the
custom size set over AV2 data), for the preset parity tests
(tests/python/test_preset_parity.py).

The worlds are parity_streams.py's (10 Hz tracks, 20-point lanes in large
world coordinates); a step is turned into the batch tensors of one preset, in
that preset's shapes and conventions (MODEL_NOTES_PRESETS.md):

  preset  T_h  frame   lane points  x_angles  speed  types        timestamp
  av1     5    0.1 s   10           20        no     all 0 (P5)   frame * 0.1
  nus     2    0.5 s   20           14        no     0..5 (P15)   (frame - 1) * 0.5

AV1 lanes are every other point of the world's 20-point lanes (10 points,
centre and angle from points 4 and 5, P11); nuScenes lanes keep 20 points with
the same pivot. nuScenes frames are every 5th world frame (2 Hz). x_angles
carries the focal-frame heading of the window's last step in its last entry
(the only one the model reads, P6) and earlier headings before it. The
preprocessing itself (window quirks, filters) is the presets-data side's and
is not what these streams check: they feed the network identical tensors on
both sides, over steps with the preset's relay indices (AV1 4 and 9, nuScenes
0 and 1) and full agent / lane padding.

Written step directories omit x_velocity_diff for these presets (as the
official batches) and store origin as float64 (P7).
"""
import math
import os
from typing import Dict, List, Sequence

import numpy as np
import torch

import parity_streams as PS
from sharp_codegen.synthetic_stream import collate

PRESET_DATA = {
    # history, lane points, x_angles length, world frames per model frame, step offsets (model frames)
    "av1": dict(history=5, points=10, angles=20, stride=1, offsets=(0, 5, 10, 15, 20, 30, 35, 40), frame=0.1),
    "nus": dict(history=2, points=20, angles=14, stride=5, offsets=(0, 1, 2, 3, 5, 6, 7, 8), frame=0.5),
}

# AV2 object type -> nuScenes getCatId-like class (0 car, 1 human, 2 bicycle, 3 truck/bus, 4 static, 5 other).
NUS_TYPE = {0: 0, 1: 1, 2: 2, 3: 2, 4: 3, 5: 4, 6: 4, 7: 5, 8: 4, 9: 5}


def process_row(world: PS.World, preset: str, step: int, max_agents: int, max_lanes: int) -> Dict[str, torch.Tensor]:
    """One focal-agent sample of `preset` at model frame `step` (history = the T_h frames before it)."""
    c = PRESET_DATA[preset]
    stride, hist = c["stride"], c["history"]
    frames = [(step - hist + i) * stride for i in range(hist)]      # world frames of the window
    tr = world.tracks
    pos = torch.from_numpy(np.stack([t.positions for t in tr]).astype(np.float32))
    head = torch.from_numpy(np.stack([t.headings for t in tr]).astype(np.float32))
    valid = torch.from_numpy(np.stack([t.valid for t in tr]))
    origin, theta, rot, order = PS.focal_frame(pos, head, valid, frames[-1], world.radius, max_agents)
    p, h, m = pos[order][:, frames].clone(), head[order][:, frames].clone(), valid[order][:, frames]
    PS.to_focal_frame(p, h, m, origin, theta, rot)
    if preset == "av1":
        types = torch.zeros(len(order), dtype=torch.float32)            # av1_dataset: x_attr zeros
    else:
        types = torch.tensor([float(NUS_TYPE[tr[int(i)].object_type]) for i in order])
    attr = types[:, None].repeat(1, 3)                                  # float32 x_attr, as both datasets
    agent_ids = torch.tensor([tr[int(i)].track_id for i in order], dtype=torch.int64)
    angles = torch.zeros(len(order), c["angles"])
    angles[:, -hist:] = h                                               # last entry: last window heading

    lanes = world.lanes[:, ::2] if c["points"] == 10 else world.lanes
    lp, l_ctr, l_ang, lv, lane_ids = PS.focal_lanes(lanes, origin, rot, world.radius, max_lanes, pivot=4)  # P11

    both = m[:, :-1] & m[:, 1:]
    p_diff = torch.zeros_like(p)
    p_diff[:, 1:] = torch.where(both[..., None], p[:, 1:] - p[:, :-1], torch.zeros_like(p[:, 1:]))
    stamp = step * 0.1 if preset == "av1" else (step - 1) * 0.5
    return {
        "x_positions_diff": p_diff, "x_velocity_diff": torch.zeros(p.shape[:2]), "x_valid_mask": m,
        "x_attr": attr, "x_centers": p[:, -1].clone(), "x_angles": angles, "lane_positions": lp,
        "lane_centers": l_ctr, "lane_angles": l_ang, "lane_valid_mask": lv, "agent_ids": agent_ids,
        "lane_ids": lane_ids, "origin": origin.view(1, 2), "theta": theta.view(1),
        "timestamp": torch.Tensor([stamp]),
    }


def _first_step(world: PS.World, preset: str) -> int:
    """The first model frame whose window lies inside the world and whose stream ends inside it."""
    c = PRESET_DATA[preset]
    return max(c["history"], math.ceil(world.start / c["stride"]))


def build_stream(worlds: Sequence[PS.World], preset: str, max_agents: int, max_lanes: int):
    c = PRESET_DATA[preset]
    starts = [_first_step(w, preset) for w in worlds]
    return [collate([process_row(w, preset, s + o, max_agents, max_lanes) for w, s in zip(worlds, starts)])
            for o in c["offsets"]]


def _long_world(world: PS.World, frames: int) -> PS.World:
    """`world` with tracks extended (last state held) to `frames` frames: nuScenes steps span 5x more."""
    tracks = []
    for t in world.tracks:
        n = len(t.valid)
        if n >= frames:
            tracks.append(t)
            continue
        pad = frames - n
        # Keep moving at the last velocity where the track is valid at its end.
        dv = t.positions[-1] - t.positions[-2] if t.valid[-1] and t.valid[-2] else np.zeros(2)
        ext = t.positions[-1] + dv * np.arange(1, pad + 1)[:, None]
        tracks.append(PS.Track(t.track_id, t.object_type, t.category,
                               np.concatenate([t.positions, np.where(t.valid[-1], ext, 0.0)]),
                               np.concatenate([t.headings, np.full(pad, t.headings[-1] if t.valid[-1] else 0.0)]),
                               np.concatenate([t.speeds, np.full(pad, t.speeds[-1] if t.valid[-1] else 0.0)]),
                               np.concatenate([t.valid, np.full(pad, bool(t.valid[-1]))])))
    return PS.World(tracks, world.lanes, world.start, world.radius)


def preset_stream(preset: str, max_agents: int, max_lanes: int, worlds: Sequence[PS.World] = None,
                  steps: Sequence[int] = None) -> List[Dict[str, torch.Tensor]]:
    """B = 3 by default: the full world (capacity rows), the small and the tiny world, 8 steps."""
    worlds = [PS.full_world(), PS.small_world(), PS.tiny_world()] if worlds is None else list(worlds)
    c = PRESET_DATA[preset]
    if c["stride"] > 1:
        need = (max(_first_step(w, preset) for w in worlds) + c["offsets"][-1]) * c["stride"] + 1
        worlds = [_long_world(w, need) for w in worlds]
    batches = build_stream(worlds, preset, max_agents, max_lanes)
    return batches if steps is None else [batches[i] for i in steps]


def write_step_dir(batch: Dict[str, torch.Tensor], path: str, preset: str) -> str:
    """The step's .npy files in the preset's official form (no x_velocity_diff, float64 origin)."""
    os.makedirs(path, exist_ok=True)
    for key, dt in PS.BATCH_DTYPES.items():
        if key == "x_velocity_diff":
            continue
        arr = batch[key].numpy()
        if key == "origin":
            arr = arr.astype(np.float64)
        elif key == "x_attr":
            arr = arr.astype(np.float32)
        elif arr.dtype != dt:
            raise TypeError(f"{key}: dtype {arr.dtype}, official {np.dtype(dt)}")
        np.save(os.path.join(path, key + ".npy"), np.ascontiguousarray(arr))
    return path


def write_stream(batches, root: str, preset: str) -> List[str]:
    return [write_step_dir(b, os.path.join(root, f"in_{i}"), preset) for i, b in enumerate(batches)]
