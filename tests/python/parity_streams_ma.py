"""Multi-agent input streams: one scene of several rows over 8 steps, for the
C++/PyTorch MA parity test and for the official MA goldens.

The world (`ma_world`) is built with tests/python/parity_streams.py's helpers
and every row is preprocessed by its `process_row` around that row's own agent
(the agent first, its own neighbours and lanes), then the rows of the scene are
padded like the official collate_fn, with `bs_indices` all 0.

What the parity stream (`parity_rows`) exercises:
  * 8 steps, 1 s apart except one 2 s gap (between steps 4 and 5), 4-5 rows;
  * a standing row agent (318: a parked vehicle that never moves);
  * a row agent entering late: 340 is unobserved before step 2 and a row from
    step 2 on (its stream has no memory at step 2: a first step while the other
    rows stream);
  * a row agent leaving: 325 is no longer a row at the last step (its stream is
    simply not used; the rows after it move up one row index);
  * context (non-row) agents entering and leaving the radius, with gaps;
  * rows of different N and M (padding inside the scene).
The golden stream (`golden_rows`) keeps the same 4 rows at every step, which is
all the official code can run.

Directory format written by `write_parity_stream(root, ...)` (read by the C++
parity test / `sharp_tensor_replay --multi-agent`):

  root/rows.json
      {"format": "sharp-ma-parity-1", "num_steps": S, "num_streams": Q,
       "steps": [{"dir": "in_<i>", "ref": "ref_<i>", "timestamp": t,
                  "rows": [{"stream": q, "track_id": id, "new": bool}, ...],
                  "dropped": [q, ...]}, ...],
       "standing_margin_m": m, "description": "..."}
    rows[r].stream is a small stream index (0..Q-1), fixed per agent, given at
    its first appearance; "new" is true when that stream has no previous step
    (run as a first step); "dropped" lists streams that were rows at the step
    before and are not rows any more (an engine may reset them). A row's own
    agent id is also agent_ids[r, 0] of the step's batch.
    standing_margin_m is the smallest distance of any standing-test norm
    (single-agent and consistency endpoints) from the 1 m threshold over the
    stream: a port within tolerance cannot flip a standing decision.
  root/in_<i>/<key>.npy
      one file per official batch key of ONE scene (parity_streams.BATCH_DTYPES,
      leading axis R = rows of that step, padded like collate_fn) plus
      bs_indices.npy (int64 [R], all 0).
  root/ref_<i>/{y_hat,pi,world_y_hat,world_pi,world_x_mode}.npy
      the reference outputs of step i (float32): y_hat (R,K,T_f,4) and pi (R,K)
      the rows' single-agent outputs; world_y_hat (K,R,T_f,2), world_pi (K,)
      logits and world_x_mode (K,R,D) of the consistency module.

Run `PYTHONPATH=codegen /usr/bin/python3 tests/python/parity_streams_ma.py OUT_DIR [--seed N]`
to write the parity stream with the reference outputs of the random MA
checkpoint of seed N (default 4, the rt_ma_seed4 fixture).
"""
import argparse
import json
import math
import os
import sys
from typing import Dict, List, Optional, Sequence

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import parity_streams as ps  # noqa: E402
from sharp_codegen.synthetic_stream import collate  # noqa: E402

STEP_OFFSETS = ps.STEP_OFFSETS           # (0, 10, 20, 30, 40, 60, 70, 80): one 2 s gap
FOCAL, MOVING, STANDING, WALKER, LATE = 301, 312, 318, 325, 340
LATE_FROM_STEP = 2
WALKER_LAST_STEP = 6                     # the walker is no row at step 7
MA_BATCH_DTYPES = dict(ps.BATCH_DTYPES, bs_indices=np.int64)


def ma_world(seed: int = 26) -> ps.World:
    """A road scene with the row agents of the MA streams and ~30 context agents.

    Seed 26 keeps every standing decision of the seed-4 checkpoint >= 1 cm from
    its 1 m threshold (standing_margin_m), so a port within tolerance cannot flip one.
    """
    rng = np.random.default_rng(seed)
    start = 10
    frames = start + STEP_OFFSETS[-1] + 1
    o = np.array([3127.4, -811.9])
    h = 0.4
    d = np.array([math.cos(h), math.sin(h)])
    n = np.array([-d[1], d[0]])
    always = np.ones(frames, bool)
    late_first = start + STEP_OFFSETS[LATE_FROM_STEP] - 6         # partial history at its first step
    tracks = [
        ps._track(FOCAL, 0, 3, o, h, 9.0, 0.02, frames, always),
        ps._track(MOVING, 0, 2, o - 10.0 * d + 3.5 * n, h, 10.0, 0.02, frames, always),
        ps._track(STANDING, 0, 2, o + 40.0 * d + 6.0 * n, h + 1.2, 0.0, 0.0, frames, always),   # parked
        ps._track(WALKER, 1, 2, o + 30.0 * d - 7.0 * n, h + math.pi / 2, 1.3, 0.0, frames, always),
        ps._track(LATE, 4, 2, o - 25.0 * d - 3.5 * n, h, 12.0, 0.02, frames,
                  ps._lifetime(frames, late_first, frames)),                                        # bus
    ]
    tracks += ps._random_others(rng, tracks[0], frames, 30, 7000, 70.0)
    lanes = ps._straight_lanes(o + [-80.0, -30.0], h, 6, 3.5, 12, 25.0, -60.0)
    lanes += ps._straight_lanes(o + [60.0, 10.0], h + math.pi / 2, 2, 3.5, 8, 20.0, -80.0)
    return ps.World(tracks, np.stack(lanes).astype(np.float32), start, radius=80.0)


def golden_rows(step: int) -> List[int]:
    """Row agents (track ids) at each step of the golden stream: always the same 4."""
    return [FOCAL, MOVING, STANDING, WALKER]


def parity_rows(step: int) -> List[int]:
    """Row agents of the parity stream: the late agent joins at step 2, the walker leaves at step 7."""
    rows = [FOCAL, MOVING, STANDING] + ([WALKER] if step <= WALKER_LAST_STEP else [])
    return rows + ([LATE] if step >= LATE_FROM_STEP else [])


def row_sample(world: ps.World, track_id: int, frame: int) -> Dict[str, torch.Tensor]:
    """The single-agent sample around one row agent (that agent first, as officially)."""
    i = next(j for j, t in enumerate(world.tracks) if t.track_id == track_id)
    order = [world.tracks[i]] + [t for j, t in enumerate(world.tracks) if j != i]
    return ps.process_row(ps.World(order, world.lanes, world.start, world.radius), frame)


def scene_batch(world: ps.World, track_ids: Sequence[int], frame: int) -> Dict[str, torch.Tensor]:
    """One scene of R rows in the official MA batch layout (collate_fn padding, bs_indices all 0)."""
    batch = collate([row_sample(world, t, frame) for t in track_ids])
    batch["bs_indices"] = torch.zeros(len(track_ids), dtype=torch.int64)
    return batch


def build_ma_stream(rows_at=parity_rows, world: Optional[ps.World] = None):
    """[(track ids, batch)] for the 8 steps."""
    world = world or ma_world()
    return [(list(rows_at(i)), scene_batch(world, rows_at(i), f)) for i, f in enumerate(world.step_frames())]


def scene_to_numpy(batch: Dict[str, torch.Tensor]) -> Dict[str, np.ndarray]:
    out = ps.batch_to_numpy(batch)
    out["bs_indices"] = np.ascontiguousarray(batch["bs_indices"].numpy().astype(np.int64))
    return out


def scene_from_numpy(arrays: Dict[str, np.ndarray]) -> Dict[str, torch.Tensor]:
    return {k: torch.from_numpy(np.array(arrays[k])) for k in MA_BATCH_DTYPES}


# ------------------------------------------------------------------ reference run
def run_reference(ma, stream, intermediates: bool = False):
    """ma_step over a stream whose rows may change: memories kept per track id."""
    from sharp_codegen.reference.multi_agent import ma_step
    memories, outs = {}, []
    for track_ids, batch in stream:
        with torch.no_grad():
            out = ma_step(ma, batch, [memories.get(t) for t in track_ids], intermediates=intermediates)
        memories = dict(zip(track_ids, out["memories"]))
        outs.append(out)
    return outs


def standing_margin(outs) -> float:
    """Smallest |d - 1 m| over rows >= 1 and steps, d = a row's nearest endpoint over the modes
    (single-agent: 4 channels) or worlds (consistency): the value each standing test thresholds."""
    m = math.inf
    for o in outs:
        if o["y_hat"].shape[0] < 2:
            continue
        sa = torch.linalg.vector_norm(o["y_hat"][1:, :, -1], dim=-1).min(dim=1).values
        world = torch.linalg.vector_norm(o["world"]["y_hat"][:, 1:, -1], dim=-1).min(dim=0).values
        m = min(m, float((sa - 1).abs().min()), float((world - 1).abs().min()))
    return m


def standing_table(outs) -> List[List[float]]:
    """Per step, per row: nearest consistency endpoint over the worlds (m); < 1 = standing."""
    return [[round(float(v), 4) for v in torch.linalg.vector_norm(o["world"]["y_hat"][:, :, -1], dim=-1).min(0).values]
            for o in outs]


def write_parity_stream(root: str, ma, stream=None) -> dict:
    """Writes the format above; returns the rows.json content."""
    stream = stream or build_ma_stream()
    outs = run_reference(ma, stream)
    streams: Dict[int, int] = {}
    steps, previous = [], []
    for i, ((track_ids, batch), out) in enumerate(zip(stream, outs)):
        in_dir, ref_dir = os.path.join(root, f"in_{i}"), os.path.join(root, f"ref_{i}")
        os.makedirs(in_dir, exist_ok=True)
        os.makedirs(ref_dir, exist_ok=True)
        for key, arr in scene_to_numpy(batch).items():
            np.save(os.path.join(in_dir, key + ".npy"), arr)
        refs = {"y_hat": out["y_hat"], "pi": out["pi"], "world_y_hat": out["world"]["y_hat"],
                "world_pi": out["world"]["pi"], "world_x_mode": out["world"]["x_mode"]}
        for key, t in refs.items():
            np.save(os.path.join(ref_dir, key + ".npy"), np.ascontiguousarray(t.numpy().astype(np.float32)))
        rows = []
        for t in track_ids:
            new = t not in streams
            streams.setdefault(t, len(streams))
            rows.append({"stream": streams[t], "track_id": t, "new": new or t not in previous})
        steps.append({"dir": f"in_{i}", "ref": f"ref_{i}", "timestamp": float(batch["timestamp"][0]), "rows": rows,
                      "dropped": [streams[t] for t in previous if t not in track_ids]})
        previous = track_ids
    meta = {"format": "sharp-ma-parity-1", "num_steps": len(stream), "num_streams": len(streams), "steps": steps,
            "standing_margin_m": standing_margin(outs), "world_endpoint_min_m": standing_table(outs),
            "description": describe(stream)}
    with open(os.path.join(root, "rows.json"), "w") as f:
        json.dump(meta, f, indent=1)
        f.write("\n")
    return meta


def describe(stream) -> str:
    lines = []
    for i, (ids, b) in enumerate(stream):
        lines.append(f"step {i}: t={float(b['timestamp'][0]):.1f} rows={ids} N={b['x_key_valid_mask'].shape[1]} "
                     f"M={b['lane_key_valid_mask'].shape[1]} agents/row={b['x_key_valid_mask'].sum(1).tolist()} "
                     f"lanes/row={b['lane_key_valid_mask'].sum(1).tolist()}")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description="Write the MA parity stream with reference outputs.")
    ap.add_argument("out")
    ap.add_argument("--seed", type=int, default=4)
    ap.add_argument("--no-biased-interaction", action="store_true")
    args = ap.parse_args()
    from sharp_codegen import random_checkpoint as rc
    from sharp_codegen.reference.multi_agent import load_ma_checkpoint
    torch.set_num_threads(1)
    ma = load_ma_checkpoint(rc.random_ma_checkpoint(args.seed, not args.no_biased_interaction))
    meta = write_parity_stream(args.out, ma)
    print(meta["description"])
    print(f"standing margin {meta['standing_margin_m']:.3g} m; nearest world endpoints per step/row: "
          f"{meta['world_endpoint_min_m']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
