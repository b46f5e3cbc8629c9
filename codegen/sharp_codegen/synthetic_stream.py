"""Deterministic synthetic SHARP input streams (no dataset needed).

Two small hand-made scenes, one per batch row, each a world of lane polylines
(20 points per segment) and agent tracks sampled at 10 Hz. A step at index s
is preprocessed the way the official AV2 dataset does it (history window
[s-10, s), focal frame, radius filter, lanes in a box with invalid points zeroed,
outlier agents dropped, position/speed differences), then the rows are padded
like the official collate_fn (zeros; ids padded with 0.2345, i.e. 0 for the int64
agent ids; masks False).

The scenes exercise what streaming depends on: agents with partial histories
and gaps, agents appearing and disappearing between steps (persisting agents keep
their ids), lanes entering and leaving, a focal heading that crosses +-pi
between steps (angle wrap of the memory pose), every actor type, padding of both
agents and lanes with different N and M per row.

One deliberate difference from AV2: the radius (agents) and half box size
(lanes) default to 50 m instead of 150 m, so that a small map has lanes entering
and leaving within three steps; the network itself never sees the radius.
"""
import math
from dataclasses import dataclass, field
from typing import Dict, List, Sequence

import numpy as np
import torch
from torch.nn.utils.rnn import pad_sequence

NUM_TIMESTEPS = 50          # 5 s of world at 10 Hz
POINTS_PER_LANE = 20
HISTORY_STEPS = 10
DEFAULT_STEPS = (20, 30, 40)
DEFAULT_RADIUS = 50.0

# object type (AV2 index) -> combined type used by the model (x_attr[..., 2])
COMBINED_TYPE = {0: 0, 1: 1, 2: 2, 3: 2, 4: 0, 5: 3, 6: 3, 7: 3, 8: 3, 9: 3}


@dataclass
class Track:
    track_id: int
    object_type: int               # AV2 ObjectType index: 0 vehicle, 1 pedestrian, 2 motorcyclist,
                                   # 3 cyclist, 4 bus, 5 static, 8 riderless bicycle, ...
    category: int                  # 3 focal, 2 scored, 1 unscored, 0 fragment
    positions: np.ndarray          # [T, 2] world
    headings: np.ndarray           # [T]
    speeds: np.ndarray             # [T]
    valid: np.ndarray              # [T] bool


@dataclass
class World:
    lanes: np.ndarray              # [L, 20, 2] world
    tracks: List[Track] = field(default_factory=list)
    focal: int = 0                 # index into tracks


# ---------------------------------------------------------------- geometry helpers
def _unit(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def _line_lane(origin, heading, s0, length, lateral):
    s = s0 + np.linspace(0.0, length, POINTS_PER_LANE)
    return origin + s[:, None] * _unit(heading) + lateral * _unit(heading + math.pi / 2)


def _arc_lane(center, radius, phi0, phi1):
    phi = np.linspace(phi0, phi1, POINTS_PER_LANE)
    return center + radius * np.stack([np.cos(phi), np.sin(phi)], -1)


def _valid(first=0, last=NUM_TIMESTEPS - 1, gaps=()):
    v = np.zeros(NUM_TIMESTEPS, dtype=bool)
    v[first:last + 1] = True
    v[list(gaps)] = False
    return v


def _line_track(tid, otype, cat, origin, heading, s0, speed, lateral, valid, rng, noise=0.03):
    t = np.arange(NUM_TIMESTEPS) * 0.1
    s = s0 + speed * t
    p = origin + s[:, None] * _unit(heading) + lateral * _unit(heading + math.pi / 2)
    p = p + rng.normal(0.0, noise, p.shape)
    h = np.full(NUM_TIMESTEPS, heading) + rng.normal(0.0, 0.01, NUM_TIMESTEPS)
    v = np.abs(speed + rng.normal(0.0, 0.05, NUM_TIMESTEPS))
    return Track(tid, otype, cat, p, h, v, valid)


def _arc_track(tid, otype, cat, center, radius, phi0, omega, valid, rng, noise=0.03):
    t = np.arange(NUM_TIMESTEPS) * 0.1
    phi = phi0 + omega * t
    p = center + radius * np.stack([np.cos(phi), np.sin(phi)], -1) + rng.normal(0.0, noise, (NUM_TIMESTEPS, 2))
    h = phi + math.copysign(math.pi / 2, omega) + rng.normal(0.0, 0.01, NUM_TIMESTEPS)
    h = (h + math.pi) % (2 * math.pi) - math.pi          # AV2 headings lie in [-pi, pi)
    v = np.abs(radius * omega + rng.normal(0.0, 0.05, NUM_TIMESTEPS))
    return Track(tid, otype, cat, p, h, v, valid)


# ---------------------------------------------------------------- the two scenes
def straight_road_world(rng: np.random.Generator) -> World:
    """Two-lane road (heading 0.35 rad) cut in 25 m segments, a side street; 9 tracks."""
    o, a = np.array([1843.7, -612.2]), 0.35
    lanes = [_line_lane(o, a, -85.0 + 25.0 * k, 25.0, lat) for k in range(7) for lat in (-1.8, 1.8)]
    side_o = o + 30.0 * _unit(a)
    lanes += [_line_lane(side_o, a + math.pi / 2, 3.0 + 20.0 * k, 20.0, 0.0) for k in range(2)]
    tr = [
        _line_track(1001, 0, 3, o, a, -40.0, 8.0, -1.8, _valid(), rng),                       # focal vehicle
        _line_track(0, 0, 1, o, a, -55.0, 10.0, 1.8, _valid(), rng),                          # the AV
        _line_track(1002, 0, 2, o, a, -12.0, 7.0, -1.8, _valid(), rng),                       # ahead
        _line_track(1003, 4, 1, o, a, 15.0, 4.0, 1.8, _valid(), rng),                         # bus
        _line_track(1004, 2, 1, o, a, -75.0, 12.0, 1.8, _valid(first=14), rng),              # appears at 14
        _line_track(1005, 0, 1, o, a, 10.0, 6.0, -1.8, _valid(last=27), rng),                # leaves after 27
        _line_track(1006, 1, 1, side_o + 1.2 * _unit(a), a + math.pi / 2, 2.0, 1.3, 0.0,
                    _valid(gaps=(16, 17, 33, 34, 36)), rng, noise=0.05),                     # pedestrian, gaps
        _line_track(1007, 5, 0, o, a, 2.0, 0.0, -4.5, _valid(), rng, noise=0.0),             # static object
        _line_track(1008, 1, 1, o, a, -30.0, 1.0, -14.0, _valid(), rng),                    # off-road: dropped
        _line_track(1009, 0, 1, o, a, -48.0, 9.0, -1.8, _valid(first=35), rng),              # appears at 35
    ]
    return World(np.stack(lanes).astype(np.float32), tr, focal=0)


def turn_world(rng: np.random.Generator) -> World:
    """A left turn on a ring road whose focal heading crosses +-pi between steps 20 and 30."""
    c, r_in, r_out = np.array([-3271.4, 905.6]), 20.0, 23.6
    lanes = [_arc_lane(c, r, 0.2 + 0.8 * k, 1.0 + 0.8 * k) for k in range(5) for r in (r_in, r_out)]
    exit_o = c + r_out * _unit(4.2)
    lanes += [_line_lane(exit_o, 4.2 - math.pi / 2, 20.0 * k, 20.0, 0.0) for k in range(4)]
    omega = 0.4
    tr = [
        _arc_track(2001, 0, 3, c, r_in, 0.57, omega, _valid(), rng),                          # focal
        _arc_track(0, 0, 1, c, r_out, 0.25, 0.42, _valid(), rng),                             # the AV
        _arc_track(2002, 3, 2, c, r_in, 1.45, 0.3, _valid(), rng),                            # cyclist ahead
        _arc_track(2003, 0, 1, c, r_out, 1.2, 0.5, _valid(first=3, last=33), rng),           # leaves after 33
        _arc_track(2004, 8, 0, c, r_out + 2.5, 2.4, 0.0, _valid(), rng, noise=0.0),          # riderless bicycle
        _arc_track(2005, 1, 1, c, r_in - 2.5, 2.9, 0.06, _valid(first=24, gaps=(37,)), rng),  # pedestrian from 24
    ]
    return World(np.stack(lanes).astype(np.float32), tr, focal=0)


def default_worlds() -> List[World]:
    rng = np.random.default_rng(20260101)
    return [straight_road_world(rng), turn_world(rng)]


# ---------------------------------------------------------------- preprocessing
def process_row(world: World, step: int, radius: float = DEFAULT_RADIUS,
                history_steps: int = HISTORY_STEPS) -> Dict[str, torch.Tensor]:
    """One focal-agent sample at `step` (history [step - T_h, step)), AV2 conventions."""
    pos = torch.from_numpy(np.stack([t.positions for t in world.tracks]).astype(np.float32))
    head = torch.from_numpy(np.stack([t.headings for t in world.tracks]).astype(np.float32))
    vel = torch.from_numpy(np.stack([t.speeds for t in world.tracks]).astype(np.float32))
    valid = torch.from_numpy(np.stack([t.valid for t in world.tracks]))
    # the raw data holds zeros where a track is not observed
    pos[~valid], head[~valid], vel[~valid] = 0.0, 0.0, 0.0
    attr = torch.tensor([[t.object_type, t.category, COMBINED_TYPE[t.object_type]] for t in world.tracks],
                        dtype=torch.uint8)
    ids = torch.tensor([t.track_id for t in world.tracks], dtype=torch.int64)

    f, last = world.focal, step - 1
    origin, theta = pos[f, last], head[f, last]
    rot = torch.stack([torch.stack([theta.cos(), -theta.sin()]), torch.stack([theta.sin(), theta.cos()])])
    keep = (torch.linalg.vector_norm(pos[:, last] - origin, dim=-1) < radius) & valid[:, last]
    keep[f] = False
    order = torch.cat([torch.tensor([f]), keep.nonzero()[:, 0]])
    win = slice(step - history_steps, step)
    p, h, v, m = pos[order, win].clone(), head[order, win].clone(), vel[order, win].clone(), valid[order, win]
    a, agent_ids = attr[order], ids[order]
    p[m] = torch.matmul(p[m] - origin, rot)
    h[m] = (h[m] - theta + math.pi) % (2 * math.pi) - math.pi

    lw = torch.from_numpy(world.lanes)
    lane_ids = torch.abs(lw[:, 9, 0] - lw[:, 9, 1])
    lp = torch.matmul(lw.reshape(-1, 2) - origin, rot).reshape(-1, lw.shape[1], 2)
    l_ctr = lp[:, 9:11].mean(dim=1)
    l_ang = torch.atan2(lp[:, 10, 1] - lp[:, 9, 1], lp[:, 10, 0] - lp[:, 9, 0])
    lv = (lp[..., 0] > -radius) & (lp[..., 0] < radius) & (lp[..., 1] > -radius) & (lp[..., 1] < radius)
    lm = lv.any(dim=-1)
    lp, l_ctr, l_ang, lv, lane_ids = lp[lm], l_ctr[lm], l_ang[lm], lv[lm], lane_ids[lm]
    lp = torch.where(lv[..., None], lp, torch.zeros_like(lp))

    # drop agents farther than 5 m from every lane point (zeroed points included), except the focal
    near = torch.cdist(p[:, history_steps - 1], lp.reshape(-1, 2)).min(dim=1).values < 5
    near[0] = True
    p, h, v, m, a, agent_ids = p[near], h[near], v[near], m[near], a[near], agent_ids[near]

    return finish_row(p, h, v, m, a, agent_ids, lp, l_ctr, l_ang, lv, lane_ids, origin, theta, step)


def finish_row(p, h, v, m, a, agent_ids, lp, l_ctr, l_ang, lv, lane_ids, origin, theta, step):
    """One row's model inputs from frame-local agents and lanes: position and speed
    differences (0 at the first step and wherever either step is invalid), centers
    at the last history step, and the official key names."""
    centers = p[:, -1].clone()
    both = m[:, :-1] & m[:, 1:]
    p_diff = torch.zeros_like(p)
    p_diff[:, 1:] = torch.where(both[..., None], p[:, 1:] - p[:, :-1], torch.zeros_like(p[:, 1:]))
    v_diff = torch.zeros_like(v)
    v_diff[:, 1:] = torch.where(both, v[:, 1:] - v[:, :-1], torch.zeros_like(v[:, 1:]))
    return {
        "x_positions_diff": p_diff, "x_velocity_diff": v_diff, "x_valid_mask": m, "x_attr": a,
        "x_centers": centers, "x_angles": h, "lane_positions": lp, "lane_centers": l_ctr,
        "lane_angles": l_ang, "lane_valid_mask": lv, "agent_ids": agent_ids, "lane_ids": lane_ids,
        "origin": origin.view(1, 2), "theta": theta.view(1), "timestamp": torch.Tensor([step * 0.1]),
    }


def collate(rows: Sequence[Dict[str, torch.Tensor]]) -> Dict[str, torch.Tensor]:
    """Pad rows into a batch like the official collate_fn (the keys the model reads)."""
    out = {}
    for key in ("x_positions_diff", "x_attr", "x_centers", "x_angles", "x_velocity_diff",
                "lane_positions", "lane_centers", "lane_angles"):
        out[key] = pad_sequence([r[key] for r in rows], batch_first=True)
    for key in ("agent_ids", "lane_ids"):
        out[key] = pad_sequence([r[key] for r in rows], batch_first=True, padding_value=0.2345)
    for key in ("x_valid_mask", "lane_valid_mask"):
        out[key] = pad_sequence([r[key] for r in rows], batch_first=True, padding_value=False)
    out["x_key_valid_mask"] = out["x_valid_mask"].any(-1)
    out["lane_key_valid_mask"] = out["lane_valid_mask"].any(-1)
    out["origin"] = torch.cat([r["origin"] for r in rows], dim=0)
    out["theta"] = torch.cat([r["theta"] for r in rows])
    out["timestamp"] = torch.cat([r["timestamp"] for r in rows])
    return out


def build_stream(steps: Sequence[int] = DEFAULT_STEPS, radius: float = DEFAULT_RADIUS,
                 worlds: Sequence[World] = None) -> List[Dict[str, torch.Tensor]]:
    """The batches of consecutive steps (B = number of worlds)."""
    worlds = default_worlds() if worlds is None else worlds
    return [collate([process_row(w, s, radius) for w in worlds]) for s in steps]


# ---------------------------------------------------------------- storage
BATCH_DTYPES = {
    "x_positions_diff": np.float32, "x_velocity_diff": np.float32, "x_valid_mask": np.bool_,
    "x_key_valid_mask": np.bool_, "x_attr": np.uint8, "x_centers": np.float32, "x_angles": np.float32,
    "lane_positions": np.float32, "lane_centers": np.float32, "lane_angles": np.float32,
    "lane_valid_mask": np.bool_, "lane_key_valid_mask": np.bool_, "agent_ids": np.int64,
    "lane_ids": np.float32, "origin": np.float32, "theta": np.float32, "timestamp": np.float32,
}
"""Batch keys and their official dtypes."""


def batch_to_numpy(batch: Dict[str, torch.Tensor]) -> Dict[str, np.ndarray]:
    out = {}
    for key, dt in BATCH_DTYPES.items():
        arr = batch[key].numpy()
        if arr.dtype != dt:
            raise TypeError(f"{key}: dtype {arr.dtype}, official {np.dtype(dt)}")
        out[key] = arr
    return out


def batch_from_npz(path: str) -> Dict[str, torch.Tensor]:
    with np.load(path) as z:
        out = {}
        for key, dt in BATCH_DTYPES.items():
            arr = z[key]
            if arr.dtype != dt:
                raise TypeError(f"{path}: {key} has dtype {arr.dtype}, expected {np.dtype(dt)}")
            out[key] = torch.from_numpy(arr.copy())
    return out
