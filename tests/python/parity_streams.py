"""Deterministic multi-step input streams in the official batch format, for the
C++/PyTorch parity tests (tests/python/test_engine_parity.py).

Each batch row is one stream (one focal agent in its own synthetic world). A
world holds agent tracks sampled at 10 Hz and a map of 20-point lane polylines
in large world coordinates (AV2 city frames are thousands of metres). A step at
frame s is preprocessed like the official AV2 dataset (history window
[s-10, s), focal frame at frame s-1, agents within the radius and valid at s-1,
lanes in the +-radius box with invalid points zeroed, position and speed
differences, timestamp s * 0.1 s) and the rows are padded like the official
collate_fn (zeros; ids padded with 0.2345, i.e. 0 for the int64 agent ids and
0.2345 for the float32 lane ids; masks False).

Two deliberate departures from the official preprocessing: the agent outlier
filter (distance to the nearest lane point) is left out, and a scene larger
than the engine's capacity is cut to the first `max_agents` / `max_lanes`
tokens in map order (focal first), so the tests control N and M exactly.

What the streams exercise (each row differs in N and M, so rows are padded):
  * 8 steps 1 s apart with one 2 s gap; per-row start frames such that the
    float32 relay index is 9 at some steps and 8 at others (t * 0.1 rounding);
  * agents appearing, disappearing, partially observed (born inside the
    window) and with gaps; every actor type; the AV (id 0) next to padding
    agents (id 0 after collate);
  * an agent id equal to a lane id (ids are compared in float32 across agents
    and lanes) and two agent ids that are equal only in float32 (2^24, 2^24+1);
  * a focal heading that crosses +-pi between steps (angle wrap of the memory
    pose); lanes entering and leaving the box and partially valid lanes;
  * full capacity (64 agents / 256 lanes) in the "full" row at some steps.
"""
import math
import os
from dataclasses import dataclass
from typing import Dict, List, Sequence

import numpy as np
import torch

from sharp_codegen.synthetic_stream import collate, finish_row  # the official collate_fn padding

HISTORY = 10
POINTS = 20
FRAME = 0.1
STEP_OFFSETS = (0, 10, 20, 30, 40, 60, 70, 80)   # frames after the first step: 1 s apart, one 2 s gap
MAX_AGENTS = 64
MAX_LANES = 256

BATCH_DTYPES = {
    "x_positions_diff": np.float32, "x_velocity_diff": np.float32, "x_valid_mask": np.bool_,
    "x_key_valid_mask": np.bool_, "x_attr": np.uint8, "x_centers": np.float32, "x_angles": np.float32,
    "lane_positions": np.float32, "lane_centers": np.float32, "lane_angles": np.float32,
    "lane_valid_mask": np.bool_, "lane_key_valid_mask": np.bool_, "agent_ids": np.int64,
    "lane_ids": np.float32, "origin": np.float32, "theta": np.float32, "timestamp": np.float32,
}
"""The batch keys the model reads, with their official dtypes."""

# AV2 object type index -> combined type (x_attr[..., 2]): vehicle, pedestrian, cyclist-like, static.
COMBINED_TYPE = {0: 0, 1: 1, 2: 2, 3: 2, 4: 0, 5: 3, 6: 3, 7: 3, 8: 3, 9: 3}


@dataclass
class Track:
    track_id: int
    object_type: int
    category: int
    positions: np.ndarray   # [F, 2] world (0 where invalid)
    headings: np.ndarray    # [F]
    speeds: np.ndarray      # [F]
    valid: np.ndarray       # [F] bool


@dataclass
class World:
    tracks: List[Track]     # tracks[0] is the focal agent
    lanes: np.ndarray       # [L, 20, 2] world, float32
    start: int              # frame of the first step
    radius: float = 150.0

    def step_frames(self) -> List[int]:
        return [self.start + o for o in STEP_OFFSETS]


# ------------------------------------------------------------------ world building
def _track(tid, otype, cat, p0, h0, speed, yaw_rate, frames, valid, accel=0.0):
    """Integrates a unicycle at 10 Hz in float64 (deterministic), returns a Track."""
    h = h0 + yaw_rate * FRAME * np.arange(frames)
    v = np.maximum(speed + accel * FRAME * np.arange(frames), 0.0)
    step = np.stack([np.cos(h), np.sin(h)], -1) * (v * FRAME)[:, None]
    pos = np.asarray(p0, np.float64) + np.concatenate([np.zeros((1, 2)), np.cumsum(step[:-1], 0)])
    head = (h + math.pi) % (2 * math.pi) - math.pi
    valid = np.asarray(valid, bool)
    pos = np.where(valid[:, None], pos, 0.0)          # the raw data holds zeros where unobserved
    head = np.where(valid, head, 0.0)
    v = np.where(valid, v, 0.0)
    return Track(tid, otype, cat, pos, head, v, valid)


def _lifetime(frames, first, last, gaps=()):
    v = np.zeros(frames, bool)
    v[max(first, 0):min(last, frames - 1) + 1] = True
    v[[g for g in gaps if 0 <= g < frames]] = False
    return v


def _straight_lanes(origin, heading, n_lines, spacing, n_segments, seg_len, s0):
    d = np.array([math.cos(heading), math.sin(heading)])
    n = np.array([-d[1], d[0]])
    lanes = []
    for i in range(n_lines):
        lat = (i - (n_lines - 1) / 2) * spacing
        for k in range(n_segments):
            s = s0 + k * seg_len + np.linspace(0.0, seg_len, POINTS)
            lanes.append(origin + s[:, None] * d + lat * n)
    return lanes


def _arc_lane(center, r, phi0, phi1):
    phi = np.linspace(phi0, phi1, POINTS)
    return center + r * np.stack([np.cos(phi), np.sin(phi)], -1)


def _random_others(rng, focal, frames, count, first_id, spread, types=(0, 1, 2, 3, 4, 5, 8)):
    """Agents around the focal path with staggered lifetimes, gaps and random types."""
    out = []
    for i in range(count):
        anchor = int(rng.integers(0, frames))
        base = focal.positions[anchor] if focal.valid[anchor] else focal.positions[focal.valid][0]
        p0 = base + rng.uniform(-spread, spread, 2)
        otype = int(types[i % len(types)])
        static = otype in (5, 8)
        speed = 0.0 if static else float(rng.uniform(0.5, 14.0 if otype in (0, 4) else 3.0))
        first = int(rng.integers(-40, frames - 5))
        last = first + int(rng.integers(8, 120))
        gaps = rng.choice(frames, size=int(rng.integers(0, 6)), replace=False) if rng.random() < 0.4 else ()
        out.append(_track(first_id + i, otype, int(rng.integers(0, 3)), p0, float(rng.uniform(-math.pi, math.pi)),
                          speed, float(rng.normal(0.0, 0.05)), frames, _lifetime(frames, first, last, gaps)))
    return out


def full_world(seed: int = 11) -> World:
    """Dense scene: over 63 other agents and 256 lanes near the focal agent at some steps."""
    rng = np.random.default_rng(seed)
    start = 10
    frames = start + STEP_OFFSETS[-1] + 1
    o = np.array([4821.37, -1936.52])
    focal = _track(301, 0, 3, o, 0.6, 9.0, 0.03, frames, np.ones(frames, bool))
    others = _random_others(rng, focal, frames, 140, 5000, 110.0)
    others.insert(3, _track(0, 0, 1, o + [12.0, 3.0], 0.62, 10.0, 0.03, frames, np.ones(frames, bool)))  # the AV
    lanes = _straight_lanes(o + [-60.0, -40.0], 0.6, 14, 9.0, 16, 22.0, -120.0)
    lanes += _straight_lanes(o + [40.0, 20.0], 0.6 + math.pi / 2, 8, 14.0, 14, 24.0, -160.0)
    lanes += [_arc_lane(o + [30.0, 90.0], r, 0.1 * k, 0.1 * k + 0.9) for k in range(6) for r in (25.0, 28.6)]
    return World([focal] + others, np.stack(lanes).astype(np.float32), start)


def small_world(seed: int = 12) -> World:
    """A few agents, 50-60 short lanes, 40 m radius; heading crosses +-pi; id collisions."""
    rng = np.random.default_rng(seed)
    start = 11                                        # relay index 8 at some steps (float32 t * 0.1)
    frames = start + STEP_OFFSETS[-1] + 1
    o = np.array([-2713.25, 855.5])
    h0 = 2.9                                          # +0.08 rad/s: crosses pi after ~3 s
    focal = _track(77, 0, 3, o, h0, 6.0, 0.08, frames, _lifetime(frames, 0, frames, gaps=(12, 13, 44)))
    d = np.array([math.cos(h0), math.sin(h0)])
    n = np.array([-d[1], d[0]])
    tracks = [
        focal,
        _track(0, 0, 1, o - 8.0 * d + 3.5 * n, h0, 6.5, 0.08, frames, np.ones(frames, bool)),               # AV
        _track(-1, 1, 1, o + 10.0 * d - 4.0 * n, h0 + 1.5, 1.2, 0.0, frames, _lifetime(frames, 5, 70)),  # = lane 0's id
        _track(1 << 24, 2, 2, o + 20.0 * d, h0, 5.0, 0.05, frames, _lifetime(frames, 0, 45)),             # 2^24
        _track((1 << 24) + 1, 3, 1, o + 25.0 * d + 2.0 * n, h0, 4.0, 0.05, frames,
               _lifetime(frames, 46, frames)),                                                           # 2^24 + 1
        _track(88, 5, 0, o + 15.0 * d + 6.0 * n, 0.3, 0.0, 0.0, frames, _lifetime(frames, 15, 25)),          # static
        _track(89, 4, 1, o + 35.0 * d - 3.5 * n, h0, 3.0, 0.1, frames,
               _lifetime(frames, 0, frames, gaps=range(44, 49))),                                        # bus, gap
        _track(90, 1, 1, o - 30.0 * d, h0 - 0.5, 1.5, 0.0, frames, _lifetime(frames, 58, frames)),            # late
    ]
    tracks += _random_others(rng, focal, frames, 4, 900, 30.0, types=(0, 1))
    # Lanes along the (curving) focal path, each ~12 m, some leaving the 40 m box.
    lanes = []
    for k in range(30):
        f = min(int(k * (frames - 1) / 29), frames - 1)
        c, hh = focal.positions[f] if focal.valid[f] else focal.positions[f - 2], h0 + 0.08 * FRAME * f
        dd = np.array([math.cos(hh), math.sin(hh)])
        nn = np.array([-dd[1], dd[0]])
        for lat in (-1.75, 1.75):
            s = np.linspace(-6.0, 6.0, POINTS)
            lanes.append(c + s[:, None] * dd + lat * nn)
    lanes.append(_arc_lane(o + 12.0 * n, 9.0, 0.0, 1.5))
    lanes = np.stack(lanes)
    # Lane 0 moved so that its point 9 is integral: its id |x9 - y9| is then an
    # exact integer, given to the pedestrian (tracks[2]): agent/lane id collision.
    lanes[0] += np.round(lanes[0, 9]) - lanes[0, 9]
    collide_id = int(abs(lanes[0, 9, 0] - lanes[0, 9, 1]))
    tracks[2].track_id = collide_id
    return World(tracks, lanes.astype(np.float32), start, radius=40.0)


def tiny_world(seed: int = 13) -> World:
    """The focal agent alone at most steps, one to three lanes."""
    rng = np.random.default_rng(seed)
    start = 27
    frames = start + STEP_OFFSETS[-1] + 1
    o = np.array([150.75, 6023.0])
    focal = _track(5, 3, 3, o, -1.2, 4.0, -0.02, frames, np.ones(frames, bool))
    d = np.array([math.cos(-1.2), math.sin(-1.2)])
    tracks = [focal, _track(6, 1, 1, o + 6.0 * d, -1.2, 1.0, 0.0, frames, _lifetime(frames, 50, 75))]
    lanes = [o + (np.linspace(-10.0, 40.0, POINTS)[:, None] + 45.0 * k) * d + rng.normal(0, 0.05, (POINTS, 2))
             for k in range(3)]
    return World(tracks, np.stack(lanes).astype(np.float32), start, radius=30.0)


# ------------------------------------------------------------------ preprocessing
def _rot(theta: torch.Tensor) -> torch.Tensor:
    return torch.stack([torch.stack([theta.cos(), -theta.sin()]), torch.stack([theta.sin(), theta.cos()])])


def focal_frame(pos: torch.Tensor, head: torch.Tensor, valid: torch.Tensor, last: int, radius: float,
                max_agents: int):
    """(origin, theta, rotation, agent order) of a sample whose focal frame is frame `last`: the focal
    agent (track 0) first, then the agents valid at `last` within `radius` of it, in track order."""
    if not bool(valid[0, last]):
        raise ValueError(f"focal agent unobserved at frame {last}")
    origin, theta = pos[0, last].clone(), head[0, last].clone()
    rot = _rot(theta)
    keep = (torch.linalg.vector_norm(pos[:, last] - origin, dim=-1) < radius) & valid[:, last]
    keep[0] = False
    order = torch.cat([torch.tensor([0]), keep.nonzero()[:, 0]])[:max_agents]
    return origin, theta, rot, order


def to_focal_frame(p: torch.Tensor, h: torch.Tensor, m: torch.Tensor, origin, theta, rot) -> None:
    """The valid (mask m) positions p and headings h, in place, into the focal frame; headings wrapped."""
    p[m] = torch.matmul(p[m] - origin, rot)
    h[m] = (h[m] - theta + math.pi) % (2 * math.pi) - math.pi


def focal_lanes(lanes: np.ndarray, origin, rot, radius: float, max_lanes: int, pivot: int):
    """(points, centres, angles, point masks, ids) of the lanes [L, P, 2] (world) in the focal frame.
    Ids are |x - y| of world point 9; centre and angle from points pivot and pivot + 1; points outside
    the +-radius box are invalid and zeroed, lanes without a valid point dropped (map order kept)."""
    lw = torch.from_numpy(lanes)
    lane_ids = torch.abs(lw[:, 9, 0] - lw[:, 9, 1])
    lp = torch.matmul(lw.reshape(-1, 2) - origin, rot).reshape(-1, lw.shape[1], 2)
    l_ctr = lp[:, pivot:pivot + 2].mean(dim=1)
    l_ang = torch.atan2(lp[:, pivot + 1, 1] - lp[:, pivot, 1], lp[:, pivot + 1, 0] - lp[:, pivot, 0])
    r = radius
    lv = (lp[..., 0] > -r) & (lp[..., 0] < r) & (lp[..., 1] > -r) & (lp[..., 1] < r)
    lm = lv.any(dim=-1).nonzero()[:, 0][:max_lanes]
    lp, l_ctr, l_ang, lv, lane_ids = lp[lm], l_ctr[lm], l_ang[lm], lv[lm], lane_ids[lm]
    lp = torch.where(lv[..., None], lp, torch.zeros_like(lp))
    return lp, l_ctr, l_ang, lv, lane_ids


def process_row(world: World, step: int, max_agents: int = MAX_AGENTS, max_lanes: int = MAX_LANES):
    """One focal-agent sample at frame `step` (history [step - 10, step)), AV2 conventions, float32 torch."""
    tr = world.tracks
    pos = torch.from_numpy(np.stack([t.positions for t in tr]).astype(np.float32))
    head = torch.from_numpy(np.stack([t.headings for t in tr]).astype(np.float32))
    vel = torch.from_numpy(np.stack([t.speeds for t in tr]).astype(np.float32))
    valid = torch.from_numpy(np.stack([t.valid for t in tr]))
    attr = torch.tensor([[t.object_type, t.category, COMBINED_TYPE[t.object_type]] for t in tr], dtype=torch.uint8)
    ids = torch.tensor([t.track_id for t in tr], dtype=torch.int64)
    origin, theta, rot, order = focal_frame(pos, head, valid, step - 1, world.radius, max_agents)
    win = slice(step - HISTORY, step)
    p, h, v, m = pos[order, win].clone(), head[order, win].clone(), vel[order, win].clone(), valid[order, win]
    a, agent_ids = attr[order], ids[order]
    to_focal_frame(p, h, m, origin, theta, rot)
    lp, l_ctr, l_ang, lv, lane_ids = focal_lanes(world.lanes, origin, rot, world.radius, max_lanes, pivot=9)
    return finish_row(p, h, v, m, a, agent_ids, lp, l_ctr, l_ang, lv, lane_ids, origin, theta, step)


def build_stream(worlds: Sequence[World]) -> List[Dict[str, torch.Tensor]]:
    """The 8 batches of a stream; row b of every batch is world b."""
    frames = [w.step_frames() for w in worlds]
    return [collate([process_row(w, f[i]) for w, f in zip(worlds, frames)]) for i in range(len(STEP_OFFSETS))]


def full_stream() -> List[Dict[str, torch.Tensor]]:
    """B = 3: full capacity row, small row, tiny row."""
    return build_stream([full_world(), small_world(), tiny_world()])


def small_stream() -> List[Dict[str, torch.Tensor]]:
    """B = 2 at small sizes only (fast)."""
    return build_stream([small_world(), tiny_world()])


# ------------------------------------------------------------------ storage
def batch_to_numpy(batch: Dict[str, torch.Tensor]) -> Dict[str, np.ndarray]:
    out = {}
    for key, dt in BATCH_DTYPES.items():
        arr = batch[key].numpy()
        if arr.dtype != dt:
            raise TypeError(f"{key}: dtype {arr.dtype}, official {np.dtype(dt)}")
        out[key] = np.ascontiguousarray(arr)
    return out


def write_step_dir(batch: Dict[str, torch.Tensor], path: str) -> str:
    os.makedirs(path, exist_ok=True)
    for key, arr in batch_to_numpy(batch).items():
        np.save(os.path.join(path, key + ".npy"), arr)
    return path


def write_stream(batches: Sequence[Dict[str, torch.Tensor]], root: str) -> List[str]:
    """Writes root/in_<i>/<key>.npy per step; returns the step directories in order."""
    return [write_step_dir(b, os.path.join(root, f"in_{i}")) for i, b in enumerate(batches)]


def describe(batches: Sequence[Dict[str, torch.Tensor]]) -> str:
    """One line per step: batch N, M and per-row valid agents/lanes, timestamps."""
    lines = []
    for i, b in enumerate(batches):
        na = b["x_key_valid_mask"].sum(1).tolist()
        nl = b["lane_key_valid_mask"].sum(1).tolist()
        ts = [round(float(t), 4) for t in b["timestamp"]]
        lines.append(f"step {i}: N={b['x_key_valid_mask'].shape[1]} M={b['lane_key_valid_mask'].shape[1]} "
                     f"agents/row={na} lanes/row={nl} t={ts}")
    return "\n".join(lines)
