#!/usr/bin/python3
"""Expected AV1 / nuScenes preprocessing tensors from the OFFICIAL SHARP code.

Not run in CI (it needs the read-only mirror of a-pru/sharp). No Argoverse 1 or
nuScenes data is here, so the worlds are synthetic; everything downstream of the
raw formats is the official code, unmodified, imported from a temporary
`git archive` export of the mirror:

AV1 (tests/data/av1_preprocess_golden/goldens.npz)
  1. Writes synthetic Argoverse-1 forecasting CSV logs (TIMESTAMP, TRACK_ID,
     OBJECT_TYPE, X, Y, CITY_NAME; 50 frames at 10 Hz; rows in timestamp order)
     and a synthetic map of 10-point centerlines (plus a few shorter ones, which
     the extractor skips).
  2. Runs the OFFICIAL `Av1Extractor.process` (src/datamodules/av1_extractor.py)
     on each CSV. Stand-ins for what is not installed: a minimal pandas
     (`read_csv`, `unique` in order of first appearance, `groupby` sorted by key)
     and `argoverse.map_representation.map_api.ArgoverseMap` (lanes whose
     bounding box meets the 2 x 200 m query box, centerlines as (P, 3) float64).
  3. Runs the OFFICIAL `Av1Dataset.process_single_agent` (av1_dataset.py) with
     conf/datamodule/av1_stream.yaml: num_historical_steps 5, radius 150,
     num_future_steps 45, split points 5, 10, 15, 20; then the official
     `collate_fn` on a batch of that one row.

nuScenes (tests/data/nuscenes_preprocess_golden/goldens.npz)
  1. Builds synthetic per-agent records in the form the official extractor's
     main() builds them (history_xy (5, 2) / future_xy (12, 2) float64 with zero
     padding, padding masks, headings, the category name), and 20-point float64
     centerlines (what the extractor's interp_arc(20, ...) returns).
  2. Runs the OFFICIAL `processAgentData` and `getCatId` (nus_extractor.py; its
     nuscenes / pyquaternion / matplotlib / scipy / tqdm / av2 imports are
     stubbed, none is called on this path).
  3. Runs the OFFICIAL `NusDataset.process_single_agent` (nus_dataset.py) with
     conf/datamodule/nus_stream.yaml: num_historical_steps 2, radius 100, the
     default num_future_steps 12, split points 4 and 5 (and 2, 3: the other
     windows a 17-frame log has), then the official `collate_fn`.
  Also writes categories.txt: getCatId of every nuScenes category name (and a
  few made-up names), for the C++ mapping.

Each goldens.npz holds the raw world (float64 as the raw formats hold it, in the
extractor's agent order: focal first) and, per case, the collated model inputs
concatenated along the token axis (as tests/data/av2_preprocess_golden). The
C++ test (tests/cpp/test_preprocess_presets.cpp) builds the world-frame
SceneInput of each case from the raw world in "official replay" mode
(docs/presets_data.md) and compares.

Usage (from the repository root):
  /usr/bin/python3 codegen/tools/make_official_preset_preprocess_goldens.py \\
      [--official-repo CLONE_OF_a-pru/sharp] [--out-root tests/data]
"""
import argparse
import io
import json
import math
import os
import platform
import sys
import tempfile
import types
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_official_preprocess_goldens import (_cpu_capability, _blas, _git_export, _git_rev,  # noqa: E402
                                              _load_file, _module)

REPO_ROOT = Path(__file__).resolve().parents[2]

AV1_SPLIT_POINTS = [5, 10, 15, 20]
AV1_FRAMES = 50
NUS_SPLIT_POINTS = [2, 3, 4, 5]  # official: [4, 5]
NUS_FRAMES = 17

NUS_CATEGORIES = [
    "vehicle.car", "vehicle.ego", "vehicle.truck", "vehicle.bus.rigid", "vehicle.bus.bendy",
    "vehicle.trailer", "vehicle.construction", "vehicle.emergency.police",
    "vehicle.emergency.ambulance", "vehicle.motorcycle", "vehicle.bicycle",
    "human.pedestrian.adult", "human.pedestrian.child", "human.pedestrian.wheelchair",
    "human.pedestrian.stroller", "human.pedestrian.personal_mobility",
    "human.pedestrian.police_officer", "human.pedestrian.construction_worker", "animal",
    "movable_object.barrier", "movable_object.trafficcone", "movable_object.pushable_pullable",
    "movable_object.debris", "static_object.bicycle_rack", "vehicle.other", "vehicle.unknown",
    "static.manmade", "static.vegetation", "flat.driveable_surface", "noise", "none", "",
]


# ---------------------------------------------------------------------------
# Stand-ins.

class _Series:
    def __init__(self, values):
        self.values = values

    def unique(self):  # pandas: order of first appearance
        _, first = np.unique(self.values, return_index=True)
        return self.values[np.sort(first)]

    def __iter__(self):
        return iter(self.values)


class _Frame:
    def __init__(self, cols):
        self._cols = cols

    def __getitem__(self, key):
        return _Series(self._cols[key])

    def groupby(self, key):  # pandas: groups sorted by key, rows in file order
        col = self._cols[key]
        for k in sorted(set(col.tolist())):
            m = col == k
            yield k, _Frame({n: v[m] for n, v in self._cols.items()})


def _read_csv(path):
    """pandas.read_csv for the AV1 columns (floats parsed correctly rounded)."""
    lines = Path(path).read_text().splitlines()
    head = lines[0].split(",")
    rows = [ln.split(",") for ln in lines[1:]]
    cols = {}
    for j, name in enumerate(head):
        vals = [r[j] for r in rows]
        if name in ("TIMESTAMP", "X", "Y"):
            cols[name] = np.array([float(v) for v in vals], dtype=np.float64)
        else:
            cols[name] = np.array(vals, dtype=object)
    return _Frame(cols)


class _Av1Map:
    """ArgoverseMap's two calls the extractor makes, over a synthetic lane table."""
    lanes = {}  # id -> (P, 3) float64

    def get_lane_ids_in_xy_bbox(self, x, y, city, r):
        out = []
        for lid, cl in self.lanes.items():
            if (cl[:, 0].min() <= x + r and cl[:, 0].max() >= x - r and cl[:, 1].min() <= y + r
                    and cl[:, 1].max() >= y - r):
                out.append(lid)
        return out

    def get_lane_segment_centerline(self, lane_id, city):
        return self.lanes[lane_id]


def load_official(official_repo, tmp):
    (tmp / "sharp").mkdir()
    _git_export(official_repo, "HEAD", ["src/datamodules"], tmp / "sharp")

    class _Unused:
        def __init__(self, *a, **k):
            raise RuntimeError("stub: not part of the official preprocessing path")

    _module("pandas", read_csv=_read_csv)
    _module("argoverse", __path__=[])
    _module("argoverse.map_representation", __path__=[])
    _module("argoverse.map_representation.map_api", ArgoverseMap=_Av1Map)
    _module("av2", __path__=[])
    _module("av2.geometry", __path__=[])
    interp = _module("av2.geometry.interpolate", interp_arc=_Unused)
    sys.modules["av2.geometry"].interpolate = interp
    for name in ("nuscenes", "nuscenes.eval", "nuscenes.eval.prediction", "nuscenes.map_expansion",
                 "nuscenes.eval.common", "scipy", "scipy.spatial", "matplotlib"):
        _module(name, __path__=[])
    _module("nuscenes", NuScenes=_Unused, __path__=[])
    _module("nuscenes.eval.prediction.splits", get_prediction_challenge_split=_Unused)
    _module("nuscenes.prediction", PredictHelper=_Unused)
    _module("nuscenes.map_expansion.map_api", NuScenesMap=_Unused)
    _module("nuscenes.map_expansion.arcline_path_utils", discretize_lane=_Unused)
    _module("nuscenes.eval.common.utils", quaternion_yaw=_Unused)
    _module("pyquaternion", Quaternion=_Unused)
    _module("matplotlib.pyplot")
    _module("scipy.spatial.transform", Rotation=_Unused)
    _module("tqdm", tqdm=_Unused)

    dm = tmp / "sharp" / "src" / "datamodules"
    _module("sharp_official", __path__=[str(tmp / "sharp" / "src")])
    _module("sharp_official.datamodules", __path__=[str(dm)])
    pkg = "sharp_official.datamodules"
    mods = {}
    for name in ("av1_extractor", "av1_dataset", "nus_extractor", "nus_dataset"):
        mods[name] = _load_file(f"{pkg}.{name}", dm / f"{name}.py", pkg)
    return mods


def _quiet(fn, *a, **k):
    import contextlib
    with contextlib.redirect_stdout(io.StringIO()):
        return fn(*a, **k)


# ---------------------------------------------------------------------------
# Synthetic worlds.

def _smooth_track(rng, start, speed, heading, frames, dt, turn=0.0):
    xy = np.zeros((frames, 2))
    h = np.zeros(frames)
    p = np.array(start, dtype=np.float64)
    a = heading
    for t in range(frames):
        xy[t] = p
        h[t] = a
        a += turn * dt + rng.normal(0, 0.01)
        p = p + speed * dt * np.array([math.cos(a), math.sin(a)])
    return xy, h


def av1_world(rng, center, n_others, n_lanes, lane_spread, far_fraction=0.2):
    """Tracks (list of (type, {frame: (x, y)})) and lanes {id: (P, 3)}."""
    cx, cy = center
    lanes = {}
    lid = 1000 + int(rng.integers(0, 1000))
    for i in range(n_lanes):
        p0 = np.array([cx + rng.uniform(-lane_spread, lane_spread), cy + rng.uniform(-lane_spread, lane_spread)])
        a = rng.uniform(-math.pi, math.pi)
        n = 6 if i % 17 == 16 else 10  # a few short ones: the extractor skips them
        pts = [p0 + k * 2.5 * np.array([math.cos(a + 0.02 * k), math.sin(a + 0.02 * k)]) for k in range(n)]
        cl = np.concatenate([np.array(pts), rng.uniform(0, 3, (n, 1))], axis=1)
        lanes[lid] = np.round(cl, 4)  # AV1 map files store a few decimals
        lid += int(rng.integers(1, 50))
    tracks = []
    # The focal AGENT: observed in every frame (as in AV1), moving.
    xy, _ = _smooth_track(rng, (cx + rng.uniform(-5, 5), cy + rng.uniform(-5, 5)), rng.uniform(3, 15),
                          rng.uniform(-math.pi, math.pi), AV1_FRAMES, 0.1, turn=rng.uniform(-0.3, 0.3))
    tracks.append(("AGENT", {t: tuple(xy[t]) for t in range(AV1_FRAMES)}))
    # Lane points to place agents near (outlier rule).
    pts = np.concatenate([cl[:, :2] for cl in lanes.values() if cl.shape[0] == 10])
    for j in range(n_others + 1):
        typ = "AV" if j == 0 else "OTHERS"
        if rng.uniform() < far_fraction:  # far from every lane or outside the radius
            start = (cx + rng.uniform(-300, 300), cy + rng.uniform(-300, 300))
        else:
            base = pts[rng.integers(0, len(pts))]
            start = (base[0] + rng.normal(0, 2.0), base[1] + rng.normal(0, 2.0))
        # Mostly slow (parked, queued, walking): near a lane for the whole log.
        speed = rng.choice([0.0, rng.uniform(0.2, 1.5), rng.uniform(0.2, 1.5), rng.uniform(5, 15)])
        xy, _ = _smooth_track(rng, start, speed, rng.uniform(-math.pi, math.pi), AV1_FRAMES, 0.1)
        if typ == "AV":
            frames = range(AV1_FRAMES)
        else:
            a = int(rng.integers(0, 25))
            b = int(rng.integers(a + 1, AV1_FRAMES + 1))
            frames = [t for t in range(a, b) if rng.uniform() > 0.15]  # gaps
            if not frames:
                frames = [a]
        tracks.append((typ, {t: (round(xy[t][0], 5), round(xy[t][1], 5)) for t in frames}))
    return tracks, lanes


def write_av1_csv(path, tracks, rng, city="PIT"):
    ts0 = 315969904.0 + float(rng.integers(0, 1000))
    tids = {}
    rows = []
    for i, (typ, fr) in enumerate(tracks):
        tid = "00000000-0000-0000-0000-%012d" % int(rng.integers(0, 10**9))
        tids[i] = tid
        for t, (x, y) in fr.items():
            rows.append((t, rng.uniform(), tid, typ, x, y))
    rows.sort()  # by frame, random order within a frame
    with open(path, "w") as f:
        f.write("TIMESTAMP,TRACK_ID,OBJECT_TYPE,X,Y,CITY_NAME\n")
        for t, _, tid, typ, x, y in rows:
            f.write(f"{ts0 + t * 0.1!r},{tid},{typ},{x!r},{y!r},{city}\n")


def av1_raw_world(csv_path, data):
    """float64 positions of every track in the extractor's row order (focal first)."""
    df = _read_csv(csv_path)
    timestamps = list(np.sort(np.unique(df["TIMESTAMP"].values)))
    actor_ids = list(df["TRACK_ID"].unique())
    types_ = {}
    xy = np.zeros((len(actor_ids), AV1_FRAMES, 2))
    valid = np.zeros((len(actor_ids), AV1_FRAMES), dtype=bool)
    for r in range(len(df["X"].values)):
        i = actor_ids.index(df["TRACK_ID"].values[r])
        t = timestamps.index(df["TIMESTAMP"].values[r])
        xy[i, t] = (df["X"].values[r], df["Y"].values[r])
        valid[i, t] = True
        types_[i] = df["OBJECT_TYPE"].values[r]
    focal = data["agent_idx"]
    order = [focal] + [i for i in range(len(actor_ids)) if types_[i] != "AGENT"]
    xy, valid = xy[order], valid[order]
    assert np.array_equal(torch.from_numpy(xy).float().numpy() * valid[..., None],
                          data["x_positions"].numpy()), "raw world != extractor positions"
    assert np.array_equal(valid, data["x_valid_mask"].numpy())
    return xy, valid


def nus_world(rng, extractor, n_agents, n_lanes, spread):
    """agent_data records as nus_extractor.py's main() builds them, and lanes (L, 20, 2)."""
    c = rng.uniform(-2000, 2000, 2)
    lanes = []
    for _ in range(n_lanes):
        p0 = c + rng.uniform(-spread, spread, 2)
        a = rng.uniform(-math.pi, math.pi)
        k = rng.uniform(-0.02, 0.02)
        length = rng.uniform(8, 60)
        s = np.linspace(0, length, 20)
        pts = np.stack([p0[0] + s * np.cos(a + k * s), p0[1] + s * np.sin(a + k * s)], axis=1)
        lanes.append(pts)
    agent_data = []
    for j in range(n_agents):
        near = rng.uniform() < 0.8
        start = c + (rng.normal(0, 30, 2) if near else rng.uniform(-160, 160, 2))
        speed = rng.choice([0.0, rng.uniform(0.5, 2), rng.uniform(4, 14)])
        xy, hd = _smooth_track(rng, start, speed, rng.uniform(-math.pi, math.pi), NUS_FRAMES, 0.5,
                               turn=rng.uniform(-0.2, 0.2))
        hd = (hd + math.pi) % (2 * math.pi) - math.pi  # quaternion_yaw range
        if j == 0:  # the focal instance: observed at the present (frame 4) and after
            first, last = int(rng.integers(0, 4)), int(rng.integers(5, NUS_FRAMES))
        else:
            first, last = int(rng.integers(0, 5)), int(rng.integers(5, NUS_FRAMES))
            if rng.uniform() < 0.1:
                first = int(rng.integers(3, 5))  # appears late (not at every split point)
        mask = np.ones(NUS_FRAMES, dtype=bool)  # padding mask
        mask[first:last + 1] = False
        if j > 0 and rng.uniform() < 0.15:  # a gap (the dataset code handles any mask)
            mask[int(rng.integers(first, last + 1))] = True
        mask[4] = mask[4] and j != 0
        xy = np.where(mask[:, None], 0.0, xy)  # np.pad's +0 where unobserved
        hd = np.where(mask, 0.0, hd)
        rec = {"type": NUS_CATEGORIES[int(rng.integers(0, len(NUS_CATEGORIES) - 3))]}
        rec["history_xy"] = torch.from_numpy(xy[:5].copy())
        rec["future_xy"] = torch.from_numpy(xy[5:].copy())
        rec["history_padding_mask"] = torch.from_numpy(mask[:5].copy())
        rec["future_padding_mask"] = torch.from_numpy(mask[5:].copy())
        rec["history_heading"] = torch.from_numpy(hd[:5].copy())
        rec["future_heading"] = torch.from_numpy(hd[5:].copy())
        agent_data.append(rec)
    return agent_data, np.array(lanes)


# ---------------------------------------------------------------------------

AGENT_KEYS = ("x_positions_diff", "x_valid_mask", "x_key_valid_mask", "x_type", "x_centers", "x_angles",
              "agent_ids")
LANE_KEYS = ("lane_positions", "lane_centers", "lane_angles", "lane_valid_mask", "lane_key_valid_mask",
             "lane_ids")


def model_inputs(b):
    r = {
        "x_positions_diff": b["x_positions_diff"][0].numpy().astype(np.float32),
        "x_valid_mask": b["x_valid_mask"][0].numpy().astype(bool),
        "x_key_valid_mask": b["x_key_valid_mask"][0].numpy().astype(bool),
        "x_type": b["x_attr"][0][:, 2].long().numpy().astype(np.int32),
        "x_centers": b["x_centers"][0].numpy().astype(np.float32),
        # The model reads x_angles[..., -1] (sharp.py L189, L246).
        "x_angles": b["x_angles"][0].numpy().astype(np.float32),
        "agent_ids": b["agent_ids"][0].numpy().astype(np.int64),
        "lane_positions": b["lane_positions"][0].numpy().astype(np.float32),
        "lane_centers": b["lane_centers"][0].numpy().astype(np.float32),
        "lane_angles": b["lane_angles"][0].numpy().astype(np.float32),
        "lane_valid_mask": b["lane_valid_mask"][0].numpy().astype(bool),
        "lane_key_valid_mask": b["lane_key_valid_mask"][0].numpy().astype(bool),
        # float32 for AV1; float64 for nuScenes (its centerlines are float64)
        "lane_ids": b["lane_ids"][0].numpy().astype(np.float64),
        "origin": b["origin"][0].numpy().astype(np.float64),
        "theta": b["theta"][0].numpy().astype(np.float32).reshape(1),
        "timestamp": b["timestamp"][0].numpy().astype(np.float32).reshape(1),
    }
    for k in ("x_positions_diff", "x_centers", "x_angles", "lane_positions", "lane_centers", "lane_angles"):
        assert b[k].dtype == torch.float32, k
    assert b["origin"].dtype == torch.float64
    return r


def pack(cases, worlds):
    """cases: list of dicts (world index, step, model inputs); worlds: list of raw dicts."""
    out = {"case_world": np.array([c["world"] for c in cases], np.int32),
           "case_step": np.array([c["step"] for c in cases], np.int32),
           "num_agents": np.array([c["in"]["x_centers"].shape[0] for c in cases], np.int32),
           "num_lanes": np.array([c["in"]["lane_centers"].shape[0] for c in cases], np.int32)}
    for k in AGENT_KEYS + LANE_KEYS:
        out[k] = np.concatenate([c["in"][k] for c in cases])
    for k in ("origin", "theta", "timestamp"):
        out[k] = np.stack([c["in"][k] for c in cases])
    out["world_num_tracks"] = np.array([w["xy"].shape[0] for w in worlds], np.int32)
    out["world_num_lanes"] = np.array([w["lanes"].shape[0] for w in worlds], np.int32)
    for k in worlds[0]:
        out["world_" + k] = np.concatenate([w[k] for w in worlds])
    return out


def make_av1(mods, tmp, seed):
    rng = np.random.default_rng(seed)
    ext = mods["av1_extractor"]
    ds_mod = mods["av1_dataset"]
    ds = _quiet(ds_mod.Av1Dataset, data_root=str(tmp), split="val", num_historical_steps=5,
                split_points=AV1_SPLIT_POINTS, radius=150.0, num_future_steps=45)
    # (others, lanes, lane spread): dense / sparse (cdist's direct form: <= 25
    # agents and <= 2 lanes, i.e. <= 25 lane points, in the box) / many agents.
    specs = [(24, 60, 120), (6, 2, 10), (90, 80, 150), (40, 40, 90), (8, 30, 60), (3, 1, 5)]
    cases, worlds = [], []
    for w, (n_others, n_lanes, spread) in enumerate(specs):
        center = (rng.uniform(-3000, 3000), rng.uniform(-3000, 3000))
        tracks, lanes = av1_world(rng, center, n_others, n_lanes, spread)
        _Av1Map.lanes = lanes
        csv = tmp / f"av1_{w}.csv"
        write_av1_csv(csv, tracks, rng)
        data = ext.Av1Extractor(radius=150).process(str(csv))
        xy, valid = av1_raw_world(csv, data)
        # The extractor's lane order (a Python set of ids) and the float64 map values.
        lp = data["lane_positions"]
        raw_lanes = []
        for l in range(lp.shape[0]):
            hits = [cl[:, :2] for cl in lanes.values()
                    if cl.shape[0] == 10 and np.array_equal(torch.from_numpy(cl[:, :2]).float().numpy(),
                                                            lp[l].numpy())]
            assert len(hits) >= 1
            raw_lanes.append(hits[0])
        worlds.append({"xy": xy, "valid": valid, "lanes": np.array(raw_lanes)})
        seq = ds.process(data, f"av1_{w}")
        for i, k in enumerate(AV1_SPLIT_POINTS):
            batch = ds_mod.collate_fn([[seq[i]]])[0]
            cases.append({"world": w, "step": k, "in": model_inputs(batch)})
            assert batch["timestamp"][0].item() == np.float32(k * 0.1)
    return cases, worlds


def make_nus(mods, tmp, seed):
    rng = np.random.default_rng(seed)
    ext = mods["nus_extractor"]
    ds_mod = mods["nus_dataset"]
    ds = _quiet(ds_mod.NusDataset, data_root=str(tmp), split="val", num_historical_steps=2,
                split_points=NUS_SPLIT_POINTS, radius=100.0)
    specs = [(15, 50, 80), (30, 90, 110), (5, 8, 30), (40, 120, 140)]
    cases, worlds, names = [], [], []
    for w, (n_agents, n_lanes, spread) in enumerate(specs):
        agent_data, lanes = nus_world(rng, ext, n_agents, n_lanes, spread)
        rec = {"scenario_id": f"nus_{w}", "track_id": "x", "origin": torch.tensor(np.zeros(2)),
               "theta": torch.tensor([0.0]).float()}
        rec = ext.processAgentData(agent_data, rec)
        rec["lane_positions"] = torch.from_numpy(np.array(lanes))
        rec["x_valid_mask"] = ~(rec["x_padding_mask"].bool())
        rec["agent_idx"] = 0
        xy = np.stack([torch.cat([a["history_xy"], a["future_xy"]]).numpy() for a in agent_data])
        hd = np.stack([torch.cat([a["history_heading"], a["future_heading"]]).numpy() for a in agent_data])
        valid = rec["x_valid_mask"].numpy().astype(bool)
        cat = np.array([ext.getCatId(a["type"]) for a in agent_data], np.int32)
        assert np.array_equal(rec["x_attr"][:, 2].numpy().astype(np.int32), cat)
        worlds.append({"xy": xy, "heading": hd, "valid": valid, "category": cat, "lanes": lanes})
        names.append([a["type"] for a in agent_data])
        seq = ds.process(rec, f"nus_{w}")
        for i, k in enumerate(NUS_SPLIT_POINTS):
            if not valid[0, k - 1]:
                continue
            batch = ds_mod.collate_fn([[seq[i]]])[0]
            cases.append({"world": w, "step": k, "in": model_inputs(batch)})
            assert batch["lane_ids"].dtype == torch.float64
    cats = [(n, ext.getCatId(n)) for n in NUS_CATEGORIES + ["vehicle.cart", "human", "xanimalx",
                                                            "vehicle.carriage", "Vehicle.car"]]
    return cases, worlds, cats, names


def write_scenario(path, dataset, w, category_names):
    """A sharp-scenario version 2 file of one synthetic world: tracks in the
    extractor's row order with the row as track id (the official agent id), the
    focal track 0, lanes in the extractor's order (ids 0..L-1); AV1 states carry
    heading and velocity 0 (the AV1 CSV has neither), nuScenes velocity 0."""
    frames = w["valid"].shape[1]
    av1 = dataset == "av1"
    lines = ["sharp-scenario 2", f"dataset {dataset}", f"scenario_id synthetic-{dataset}-0",
             "city synthetic", "map_id 0", f"num_timesteps {frames}", f"num_history {20 if av1 else 5}",
             f"timestep_s {0.1 if av1 else 0.5!r}", "start_timestamp_ns 0",
             f"end_timestamp_ns {(frames - 1) * (100000000 if av1 else 500000000)}", "focal_track 0",
             "av_track -", "scored_tracks 0", f"tracks {w['xy'].shape[0]}"]
    for i in range(w["xy"].shape[0]):
        steps = [t for t in range(frames) if w["valid"][i, t]]
        otype = ("AGENT" if i == 0 else "OTHERS") if av1 else category_names[i]
        lines.append(f"track {i} {otype} {3 if i == 0 else 1} {len(steps)}")
        for t in steps:
            h = 0.0 if av1 else float(w["heading"][i, t])
            lines.append(f"{t} {float(w['xy'][i, t, 0])!r} {float(w['xy'][i, t, 1])!r} {h!r} 0 0")
    lanes = w["lanes"]
    lines.append(f"lanes {lanes.shape[0]}")
    for l in range(lanes.shape[0]):
        lines.append(f"lane {l} VEHICLE 0 {lanes.shape[1]}")
        lines += [f"{float(x)!r} {float(y)!r} 0" for x, y in lanes[l]]
    lines.append("end")
    text = "\n".join(lines) + "\n"
    for ln in lines:
        assert len(ln) <= 255 and "e+" not in ln and "inf" not in ln and "nan" not in ln, ln
    Path(path).write_text(text)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--official-repo", default=os.environ.get("SHARP_OFFICIAL_REPO", "a-pru-sharp"))
    ap.add_argument("--out-root", default=str(REPO_ROOT / "tests" / "data"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        mods = load_official(args.official_repo, tmp)
        (tmp / "val").mkdir()
        av1_cases, av1_worlds = make_av1(mods, tmp, 11)
        nus_cases, nus_worlds, cats, nus_names = make_nus(mods, tmp, 12)
    prov = {"official_commit": _git_rev(args.official_repo, "HEAD"), "torch": torch.__version__,
            "cpu_capability": _cpu_capability(), "blas": _blas(), "numpy": np.__version__,
            "python": platform.python_version(), "machine": platform.machine()}
    for name, cases, worlds, extra in (("av1", av1_cases, av1_worlds, None),
                                       ("nuscenes", nus_cases, nus_worlds, cats)):
        out = Path(args.out_root) / f"{name}_preprocess_golden"
        out.mkdir(parents=True, exist_ok=True)
        np.savez(out / "goldens.npz", **pack(cases, worlds))
        p = dict(prov)
        p["cases"] = len(cases)
        p["steps"] = sorted({c["step"] for c in cases})
        p["agents_min_max"] = [int(min(c["in"]["x_centers"].shape[0] for c in cases)),
                               int(max(c["in"]["x_centers"].shape[0] for c in cases))]
        p["lanes_min_max"] = [int(min(c["in"]["lane_centers"].shape[0] for c in cases)),
                              int(max(c["in"]["lane_centers"].shape[0] for c in cases))]
        (out / "provenance.json").write_text(json.dumps(p, indent=1, sort_keys=True) + "\n")
        if extra is not None:
            (out / "categories.txt").write_text(
                "# category name -> getCatId (official nus_extractor.py); one per line: id<TAB>name\n" +
                "".join(f"{i}\t{n}\n" for n, i in extra))
        print(name, p["cases"], "cases, agents", p["agents_min_max"], "lanes", p["lanes_min_max"])
    # World 0 of each preset as a sharp-scenario version 2 file (docs/scenario_format.md).
    write_scenario(Path(args.out_root) / "av1_preprocess_golden" / "world0.scenario", "av1", av1_worlds[0], None)
    write_scenario(Path(args.out_root) / "nuscenes_preprocess_golden" / "world0.scenario", "nuscenes",
                   nus_worlds[0], nus_names[0])


if __name__ == "__main__":
    main()
