#!/usr/bin/python3
"""Expected preprocessing tensors from the OFFICIAL SHARP code, for the C++ parity test.

Not run in CI (it needs the read-only mirrors of the official repositories). It
writes tests/data/av2_preprocess_golden/ (see the README there):

  1. Loads the real AV2 scenario: tracks (float64, in the parquet's row order)
     from scenario_world.json, or from the project's scenario file when
     --scenario-file is given; lane boundaries from the raw map JSON
     log_map_archive_*.json, in the file's lane-segment order.
  2. Runs the OFFICIAL extractor, `Av2Extractor.process` of
     src/datamodules/av2_extractor.py, unmodified, imported from a temporary
     export of the official repository. Only its two inputs are replaced (the
     av2 package, pandas and pyarrow are not installed here):
       - `load_av2_df` returns a minimal pandas stand-in (_Frame below) holding
         the parquet's columns row for row, and a minimal ArgoverseStaticMap
         stand-in (_StaticMap) built exactly as av2's ArgoverseStaticMap.from_json
         builds its lane segments (dict over the JSON's lane_segments in file
         order; boundaries as np.vstack of np.array([x, y, z]) per point);
       - `av2.geometry.interpolate` is av2-api v0.3.5's own file, imported from a
         temporary export (scipy and av2.geometry.se3, which compute_midpoint_line
         does not use, are stubbed); av2's ObjectType is av2-api's own
         data_schema.py. So the centerlines are av2's compute_midpoint_line(...,
         num_interp_pts=20) run by numpy here.
  3. Runs the OFFICIAL `Av2Dataset.process_single_agent` (src/datamodules/
     av2_dataset.py, unmodified) with num_historical_steps 10, radius 150 and
     num_future_steps 60 for cur_step 10, 20, 30, 40, 50 (conf/datamodule/
     av2_stream.yaml's split points up to 5 s) and every agent valid at frame
     cur_step - 1 as the target, then the OFFICIAL `collate_fn` on a batch of
     that one row. It checks that num_future_steps 0 gives the same inputs.
  4. Writes goldens.npz (all cases, concatenated along the token axis; stored
     uncompressed so that the C++ test reads it without zlib, through
     tests/cpp/support/npy_lite.h), scene.txt (the float64 scene the C++ test
     feeds to the library: the same values as step 1), the same two for a
     synthetic scene (make_synthetic_scene: the cases the real one does not
     reach) and torch_math_cases.npz (torch.sin/cos/atan2 of random float32
     arguments), and provenance.json.

Usage (from the repository root):
  /usr/bin/python3 codegen/tools/make_official_preprocess_goldens.py \\
      [--official-repo CLONE_OF_a-pru/sharp] \\
      [--av2-repo CLONE_OF_argoverse/av2-api] \\
      [--scenario-dir tests/data/av2/0a1e6f0a-1817-4a98-b02e-db8c9327d151] \\
      [--scenario-file PATH.scenario] [--out tests/data/av2_preprocess_golden]
"""
import argparse
import contextlib
import enum
import importlib.util
import io
import json
import os
import platform
import subprocess
import sys
import tempfile
import types
from pathlib import Path

import numpy as np
import torch

REPO_ROOT = Path(__file__).resolve().parents[2]
SCENARIO_ID = "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
SPLIT_POINTS = [10, 20, 30, 40, 50]
NUM_HISTORICAL_STEPS = 10
RADIUS = 150.0
AV2_TAG = "v0.3.5"  # the version the official requirements.txt pins

OBJECT_TYPES = ("vehicle", "pedestrian", "motorcyclist", "cyclist", "bus", "static",
                "background", "construction", "riderless_bicycle", "unknown")

LAST_SCENE_TIMESTEP = SPLIT_POINTS[-1] - 1  # scene.txt keeps the frames the windows use


# ---------------------------------------------------------------------------
# Official code, imported from temporary exports of the mirrors.

def _git_export(repo: str, rev: str, paths, dest: Path):
    """`git archive` of `paths` at `rev` into dest (files, not a checkout)."""
    data = subprocess.run(["git", "-C", repo, "archive", "--format=tar", rev, *paths],
                          check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=data, check=True)


def _git_rev(repo: str, rev: str) -> str:
    return subprocess.run(["git", "-C", repo, "rev-parse", rev + "^{commit}"], check=True,
                          capture_output=True, text=True).stdout.strip()


def _cpu_capability() -> str:
    for line in torch.__config__.show().splitlines():
        if "CPU capability usage" in line:
            return line.split(":", 1)[1].strip()
    return "unknown"


def _blas() -> str:
    for line in torch.__config__.show().splitlines():
        if "BLAS_INFO=" in line:
            blas = line.split("BLAS_INFO=", 1)[1].split(",")[0]
            lib = os.path.realpath("/usr/lib/x86_64-linux-gnu/libblas.so.3")
            return f"{blas} ({lib})"
    return "unknown"


def _module(name: str, **attrs):
    m = types.ModuleType(name)
    m.__dict__.update(attrs)
    sys.modules[name] = m
    return m


def _load_file(name: str, path: Path, package: str = None):
    spec = importlib.util.spec_from_file_location(name, path)
    m = importlib.util.module_from_spec(spec)
    if package is not None:
        m.__package__ = package
    sys.modules[name] = m
    spec.loader.exec_module(m)
    return m


def load_official(official_repo: str, av2_repo: str, tmp: Path):
    """Imports av2_extractor.py, av2_dataset.py (official) and av2's interpolate."""
    _git_export(official_repo, "HEAD", ["src/datamodules"], tmp / "sharp")
    _git_export(av2_repo, AV2_TAG, ["src/av2/geometry/interpolate.py",
                                    "src/av2/datasets/motion_forecasting/data_schema.py"], tmp / "av2")

    # Stubs for what the imported files import but the used code paths never call.
    class _Unused:
        def __init__(self, *a, **k):
            raise RuntimeError("stub: not part of the official preprocessing path")

    _module("scipy", __path__=[])
    _module("scipy.spatial", __path__=[])
    _module("scipy.spatial.transform", Rotation=_Unused, Slerp=_Unused)
    _module("pandas", read_parquet=_Unused)
    _module("av2", __path__=[])
    _module("av2.utils", __path__=[])
    _module("av2.utils.typing", NDArrayFloat=np.ndarray, NDArrayInt=np.ndarray, NDArrayBool=np.ndarray)
    _module("av2.utils.dataclass", dataclass_eq=lambda a, b: a == b)
    _module("av2.geometry", __path__=[])
    _module("av2.geometry.se3", SE3=_Unused)
    _module("av2.datasets", __path__=[])
    _module("av2.datasets.motion_forecasting", __path__=[])
    _module("av2.map", __path__=[])
    _module("av2.map.map_api", ArgoverseStaticMap=_Unused)

    class LaneType(str, enum.Enum):  # av2.map.lane_segment.LaneType
        VEHICLE = "VEHICLE"
        BIKE = "BIKE"
        BUS = "BUS"

    _module("av2.map.lane_segment", LaneType=LaneType)
    av2_root = tmp / "av2" / "src" / "av2"
    interp = _load_file("av2.geometry.interpolate", av2_root / "geometry" / "interpolate.py")
    sys.modules["av2.geometry"].interpolate = interp
    _load_file("av2.datasets.motion_forecasting.data_schema",
               av2_root / "datasets" / "motion_forecasting" / "data_schema.py")

    dm = tmp / "sharp" / "src" / "datamodules"
    _module("sharp_official", __path__=[str(tmp / "sharp" / "src")])
    _module("sharp_official.datamodules", __path__=[str(dm)])
    _load_file("sharp_official.datamodules.av2_data_utils", dm / "av2_data_utils.py", "sharp_official.datamodules")
    extractor = _load_file("sharp_official.datamodules.av2_extractor", dm / "av2_extractor.py",
                           "sharp_official.datamodules")
    dataset = _load_file("sharp_official.datamodules.av2_dataset", dm / "av2_dataset.py",
                         "sharp_official.datamodules")
    return extractor, dataset, LaneType


# ---------------------------------------------------------------------------
# Minimal stand-ins for a pandas DataFrame (of the parquet) and av2's static map.

class _Series:
    def __init__(self, values: np.ndarray):
        self.values = values

    def unique(self):  # pandas: order of first appearance
        _, first = np.unique(self.values, return_index=True)
        return self.values[np.sort(first)]

    def __eq__(self, other):
        return _Series(self.values == other)

    def __iter__(self):
        return iter(self.values)


class _Frame:
    """The DataFrame operations av2_extractor.py uses, with pandas' semantics."""

    def __init__(self, columns: dict):
        self._cols = columns

    def __getattr__(self, name):
        cols = self.__dict__.get("_cols")
        if cols is not None and name in cols:
            return _Series(cols[name])
        raise AttributeError(name)

    def __getitem__(self, key):
        if isinstance(key, str):
            return _Series(self._cols[key])
        if isinstance(key, list):  # df[[a, b]].values: pandas gives the (n, 2) block transposed (F order)
            return types.SimpleNamespace(values=np.asfortranarray(np.stack([self._cols[k] for k in key], axis=1)))
        if isinstance(key, _Series):  # boolean row mask
            return _Frame({k: v[key.values] for k, v in self._cols.items()})
        raise TypeError(key)

    def groupby(self, key):  # pandas: groups sorted by key, rows in original order within a group
        col = self._cols[key]
        for k in sorted(set(col.tolist())):
            yield k, self[_Series(col == k)]


class _Polyline:
    def __init__(self, json_points):  # av2 Polyline.from_json_data + .xyz
        self.xyz = np.vstack([np.array([v["x"], v["y"], v["z"]]) for v in json_points])


class _StaticMap:
    def __init__(self, map_json: dict, lane_type_cls):
        self.vector_lane_segments = {}
        for ls in map_json["lane_segments"].values():  # ArgoverseStaticMap.from_json order
            self.vector_lane_segments[ls["id"]] = types.SimpleNamespace(
                id=ls["id"], lane_type=lane_type_cls(ls["lane_type"]),
                left_lane_boundary=_Polyline(ls["left_lane_boundary"]),
                right_lane_boundary=_Polyline(ls["right_lane_boundary"]),
                is_intersection=ls["is_intersection"])

    def get_scenario_lane_segments(self):
        return list(self.vector_lane_segments.values())

    def lane_is_in_intersection(self, lane_segment_id):
        return self.vector_lane_segments[lane_segment_id].is_intersection


# ---------------------------------------------------------------------------
# Scenario sources.

def tracks_from_world_json(path: Path):
    w = json.loads(path.read_text())
    out = []
    for t in w["tracks"]:
        out.append(dict(track_id=t["track_id"], object_type=t["object_type"],
                        category=t["object_category"], timesteps=list(t["timesteps"]),
                        x=t["position_x"], y=t["position_y"], heading=t["heading"],
                        vx=t["velocity_x"], vy=t["velocity_y"]))
    return w, out


def tracks_from_scenario_file(path: Path):
    sys.path.insert(0, str(REPO_ROOT / "tests" / "python"))
    import scenario_file  # the project's reader (docs/scenario_format.md)
    sc = scenario_file.read(str(path))
    out = [dict(track_id=t.track_id, object_type=t.object_type, category=t.category,
                timesteps=list(t.timesteps), x=t.x, y=t.y, heading=t.heading, vx=t.vx, vy=t.vy)
           for t in sc.tracks]
    return sc, out


def frame_from_tracks(tracks, city: str, scenario_id: str) -> _Frame:
    cols = {k: [] for k in ("track_id", "object_type", "object_category", "timestep", "position_x",
                            "position_y", "heading", "velocity_x", "velocity_y", "city")}
    for t in tracks:
        for i, ts in enumerate(t["timesteps"]):
            cols["track_id"].append(t["track_id"])
            cols["object_type"].append(t["object_type"])
            cols["object_category"].append(t["category"])
            cols["timestep"].append(ts)
            cols["position_x"].append(t["x"][i])
            cols["position_y"].append(t["y"][i])
            cols["heading"].append(t["heading"][i])
            cols["velocity_x"].append(t["vx"][i])
            cols["velocity_y"].append(t["vy"][i])
            cols["city"].append(city)
    arrays = {}
    for k, v in cols.items():
        if k in ("track_id", "object_type", "city"):
            arrays[k] = np.array(v, dtype=object)
        elif k in ("object_category", "timestep"):
            arrays[k] = np.array(v, dtype=np.int64)
        else:
            arrays[k] = np.array(v, dtype=np.float64)
    return _Frame(arrays)


# ---------------------------------------------------------------------------

AGENT_KEYS = ("x_positions_diff", "x_velocity_diff", "x_valid_mask", "x_key_valid_mask", "x_type",
              "x_centers", "x_angles", "agent_ids")
LANE_KEYS = ("lane_positions", "lane_centers", "lane_angles", "lane_valid_mask", "lane_key_valid_mask",
             "lane_ids")


def model_inputs(batch: dict) -> dict:
    """The ModelInput fields of row 0 of a collated batch, as numpy."""
    r = {
        "x_positions_diff": batch["x_positions_diff"][0].numpy().astype(np.float32),
        "x_velocity_diff": batch["x_velocity_diff"][0].numpy().astype(np.float32),
        "x_valid_mask": batch["x_valid_mask"][0].numpy().astype(bool),
        "x_key_valid_mask": batch["x_key_valid_mask"][0].numpy().astype(bool),
        "x_type": batch["x_attr"][0][:, 2].numpy().astype(np.int32),
        "x_centers": batch["x_centers"][0].numpy().astype(np.float32),
        "x_angles": batch["x_angles"][0].numpy().astype(np.float32),
        "agent_ids": batch["agent_ids"][0].numpy().astype(np.int64),
        "lane_positions": batch["lane_positions"][0].numpy().astype(np.float32),
        "lane_centers": batch["lane_centers"][0].numpy().astype(np.float32),
        "lane_angles": batch["lane_angles"][0].numpy().astype(np.float32),
        "lane_valid_mask": batch["lane_valid_mask"][0].numpy().astype(bool),
        "lane_key_valid_mask": batch["lane_key_valid_mask"][0].numpy().astype(bool),
        "lane_ids": batch["lane_ids"][0].numpy().astype(np.float32),
        "origin": batch["origin"][0].numpy().astype(np.float32),
        "theta": batch["theta"][0].numpy().astype(np.float32).reshape(1),
        "timestamp": batch["timestamp"][0].numpy().astype(np.float32).reshape(1),
    }
    for k in ("x_positions_diff", "x_velocity_diff", "x_centers", "x_angles", "lane_positions",
              "lane_centers", "lane_angles", "lane_ids"):
        assert batch[k].dtype == torch.float32, k
    return r


def cdist_margin(raw: dict, idx: int, step: int, case: dict) -> float:
    """Smallest |distance to the nearest kept lane point - 5 m| over the agents that pass
    the radius rule (the target excluded), in float64: how far the official outlier
    decisions are from flipping under a different rounding of torch.cdist."""
    last = step - 1
    origin = raw["x_positions"][idx, last].double().numpy()
    theta = float(raw["x_angles"][idx, last])
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    pos = raw["x_positions"][:, last].double().numpy()
    cand = (np.linalg.norm(pos - origin, axis=-1) < RADIUS) & raw["x_valid_mask"][:, last].numpy()
    cand[idx] = False
    if not cand.any():
        return float("inf")
    p = (pos[cand] - origin) @ rot
    lanes = case["lane_positions"].reshape(-1, 2).astype(np.float64)
    d = np.sqrt(((p[:, None, :] - lanes[None]) ** 2).sum(-1)).min(1)
    return float(np.abs(d - 5.0).min())


def write_scene_txt(path: Path, tracks, lanes):
    """The C++ test's input: tracks in the extractor's order with their states at
    timesteps 0..LAST_SCENE_TIMESTEP (shortest round-trip float64), lanes (map id, 20x2
    float64 centerline of av2's compute_midpoint_line) in map order. Format:
      sharp-preprocess-scene 1
      tracks <N>
      track <int id (AV = 0)> <object type index, OBJECT_TYPE_MAP> <K>   then K lines:
      <timestep> <x> <y> <heading> <vx> <vy>
      lanes <L>
      lane <map id>   then 20 lines: <x> <y>
      end
    """
    kept = []
    for t in tracks:
        n = sum(1 for ts in t["timesteps"] if ts <= LAST_SCENE_TIMESTEP)
        if n:
            kept.append((t, n))
    lines = ["sharp-preprocess-scene 1", f"tracks {len(kept)}"]
    for t, n in kept:
        tid = 0 if t["track_id"] == "AV" else int(t["track_id"])
        lines.append(f"track {tid} {OBJECT_TYPES.index(t['object_type'])} {n}")
        for i, ts in enumerate(t["timesteps"][:n]):
            vals = (t["x"][i], t["y"][i], t["heading"][i], t["vx"][i], t["vy"][i])
            lines.append(f"{ts} " + " ".join(repr(float(v)) for v in vals))
    lines.append(f"lanes {len(lanes)}")
    for lane_id, cl in lanes:
        lines.append(f"lane {lane_id}")
        for x, y in cl:
            lines.append(f"{float(x)!r} {float(y)!r}")
    lines.append("end")
    path.write_text("\n".join(lines) + "\n")


def write_torch_math_cases(path: Path, n: int = 2048):
    """torch.sin/cos of float32 (incl. 0-d, as theta) and torch.atan2 on whole 16-blocks."""
    rng = np.random.default_rng(20240601)
    th = np.concatenate([rng.uniform(-np.pi, np.pi, n - 256),
                         rng.uniform(-124.9, 124.9, 128),
                         rng.uniform(-1e-3, 1e-3, 128)]).astype(np.float32)
    cos = np.array([torch.cos(torch.tensor(t)).item() for t in th[:64]] +
                   list(torch.cos(torch.from_numpy(th[64:])).numpy()), np.float32)
    sin = np.array([torch.sin(torch.tensor(t)).item() for t in th[:64]] +
                   list(torch.sin(torch.from_numpy(th[64:])).numpy()), np.float32)
    y = (rng.standard_normal(n) * rng.choice([1e-3, 1.0, 50.0], n)).astype(np.float32)
    x = (rng.standard_normal(n) * rng.choice([1e-3, 1.0, 50.0], n)).astype(np.float32)
    assert n % 16 == 0  # every element in a vectorised (SLEEF) block
    at = torch.atan2(torch.from_numpy(y), torch.from_numpy(x)).numpy()
    np.savez(path, theta=th, sin=sin, cos=cos, atan2_y=y, atan2_x=x, atan2=at)


def make_synthetic_scene(seed: int = 7):
    """A scene the real one does not reach: one lane inside the box and at most 25
    agents at step 10 (torch.cdist's direct form), 30 agents at step 50 (its
    matrix-product form with r1 > 25 but only 20 lane points), agents placed 5 m
    +- 1e-4 from a lane point, headings far outside [-pi, pi) and on the wrap
    boundary, gaps in tracks, every object type, the AV. Returns (tracks, map_json)
    in the forms tracks_from_world_json / the raw map file give."""
    rng = np.random.default_rng(seed)
    # Lane 1: a gentle arc near the origin; lane 2: 400 m away (never in a box).
    def arc(x0, y0):
        t = np.linspace(0.0, 1.0, 15)
        cx = x0 - 30.0 + 60.0 * t
        cy = y0 + 8.0 * np.sin(np.pi * t)
        dx, dy = np.gradient(cx), np.gradient(cy)
        nx, ny = -dy / np.hypot(dx, dy), dx / np.hypot(dx, dy)
        left = [{"x": float(a + 1.8 * u), "y": float(b + 1.8 * v), "z": 0.0} for a, b, u, v in zip(cx, cy, nx, ny)]
        right = [{"x": float(a - 1.8 * u), "y": float(b - 1.8 * v), "z": 0.0} for a, b, u, v in zip(cx, cy, nx, ny)]
        return left, right
    map_json = {"lane_segments": {}}
    for lid, (x0, y0) in ((901, (1000.0, 2000.0)), (902, (1400.0, 2000.0))):
        left, right = arc(x0, y0)
        map_json["lane_segments"][str(lid)] = {
            "id": lid, "lane_type": "VEHICLE", "is_intersection": False, "left_lane_boundary": left,
            "right_lane_boundary": right, "left_lane_mark_type": "NONE", "right_lane_mark_type": "NONE",
            "predecessors": [], "successors": [], "left_neighbor_id": None, "right_neighbor_id": None}
    interp = sys.modules["av2.geometry.interpolate"]
    ls = map_json["lane_segments"]["901"]
    center = interp.compute_midpoint_line(_Polyline(ls["left_lane_boundary"]).xyz,
                                          _Polyline(ls["right_lane_boundary"]).xyz, num_interp_pts=20)[0][:, :2]

    tracks = []
    offsets = [0.0, 1.0, 3.0, 4.9, 4.9999, 5.0001, 5.2, 7.0, 2.0, 4.99999, 5.00001, 0.5]
    specials = [np.pi, -np.pi, 2 * np.pi, 7.0, -9.5, 3 * np.pi, 0.0, -0.0, 12.56, -6.2832]
    for i in range(30):
        p = center[(3 + 5 * i) % 20]
        normal = np.array([-(center[10, 1] - center[9, 1]), center[10, 0] - center[9, 0]])
        normal /= np.linalg.norm(normal)
        off = offsets[i % len(offsets)] * (1 if i % 2 else -1)
        base = p + off * normal
        late = i >= 14  # appears only after step 10: 14 agents at step 10, 30 at step 50
        t0 = 35 if late else 0
        steps = [t for t in range(t0, 60) if not (i % 5 == 2 and 4 <= t % 10 <= 5)]  # gaps
        if i == 0:
            steps = list(range(0, 60))  # one track spans every timestep (the extractor indexes timesteps)
        if i == 6:
            steps = [t for t in steps if t % 10 != 9]  # never valid at a window's last frame
        heading0 = specials[i % len(specials)]
        xs, ys, hs, vxs, vys = [], [], [], [], []
        for t in steps:
            ang = heading0 + 0.05 * (t - 30) * (1 if i % 3 else -1)
            speed = 0.0 if i % 7 == 3 else 1.5 + 0.1 * i
            # positions end at `base` at t = 49 and t = 9 (decisions near 5 m at steps 10 and 50)
            xs.append(float(base[0] + 0.001 * (t - 49) * speed * (1 if t >= 30 else 0)))
            ys.append(float(base[1] + rng.normal(0.0, 1e-3) * (t not in (9, 49))))
            hs.append(float(ang))
            vxs.append(float(speed * np.cos(ang)))
            vys.append(float(speed * np.sin(ang)))
        tid = "AV" if i == 29 else str(300000 + 17 * i)
        tracks.append(dict(track_id=tid, object_type=OBJECT_TYPES[i % len(OBJECT_TYPES)], category=1,
                           timesteps=steps, x=xs, y=ys, heading=hs, vx=vxs, vy=vys))
    # One more, 200 m from everything (outside every radius).
    tracks.append(dict(track_id="399999", object_type="vehicle", category=3, timesteps=list(range(0, 60)),
                       x=[1000.0 + 200.0] * 60, y=[2150.0] * 60, heading=[0.5] * 60, vx=[0.0] * 60,
                       vy=[0.0] * 60))
    return tracks, map_json


def run_official(extractor_mod, dataset_mod, lane_type_cls, tmp: Path, tracks, map_json, city, steps):
    """Runs the official extractor and process_single_agent + collate_fn for every
    (step, valid target). Returns (raw, cases, lanes64, margins, counts)."""
    frame = frame_from_tracks(tracks, city, SCENARIO_ID)
    static_map = _StaticMap(map_json, lane_type_cls)
    extractor_mod.load_av2_df = lambda raw_path: (frame, static_map, SCENARIO_ID)
    with contextlib.redirect_stdout(io.StringIO()):
        raw = extractor_mod.Av2Extractor(radius=150, mode="val").process(Path("unused.parquet"))
        ds = dataset_mod.Av2Dataset(data_root=tmp / "data", split="val", num_historical_steps=NUM_HISTORICAL_STEPS,
                                    split_points=steps, radius=RADIUS, num_future_steps=60)
        ds0 = dataset_mod.Av2Dataset(data_root=tmp / "data", split="val", num_historical_steps=NUM_HISTORICAL_STEPS,
                                     split_points=steps, radius=RADIUS, num_future_steps=0)
    collate_fn = dataset_mod.collate_fn

    # The centerlines the extractor used (float64, av2's compute_midpoint_line).
    interp = sys.modules["av2.geometry.interpolate"]
    lanes64 = [(seg.id, interp.compute_midpoint_line(seg.left_lane_boundary.xyz, seg.right_lane_boundary.xyz,
                                                     num_interp_pts=20)[0][:, :2])
               for seg in static_map.get_scenario_lane_segments()]
    assert torch.equal(raw["lane_positions"], torch.from_numpy(np.stack([c for _, c in lanes64])).float())
    assert raw["agent_ids"] == [t["track_id"] for t in tracks]

    cases, margins, counts, no_lane = [], [], [], []
    for step in steps:
        for idx in range(len(raw["agent_ids"])):
            if not bool(raw["x_valid_mask"][idx, step - 1]):
                continue
            try:
                sample = ds.process_single_agent(raw, idx, step)
            except IndexError as e:  # no lane in the target's box: cdist(...).min(dim=1) on 0 points
                assert "non-zero size" in str(e), e
                no_lane.append((step, 0 if raw["agent_ids"][idx] == "AV" else int(raw["agent_ids"][idx])))
                continue
            c = model_inputs(collate_fn([[sample]])[0])
            c0 = model_inputs(collate_fn([[ds0.process_single_agent(raw, idx, step)]])[0])
            for k in c:
                assert np.array_equal(c[k], c0[k]), f"num_future_steps changes {k}"
            c["step"] = step
            c["target_id"] = 0 if raw["agent_ids"][idx] == "AV" else int(raw["agent_ids"][idx])
            cases.append(c)
            margins.append(cdist_margin(raw, idx, step, c))
            counts.append((len(c["agent_ids"]), len(c["lane_ids"])))
    return raw, cases, lanes64, margins, counts, no_lane


def save_cases(path: Path, cases, no_lane=()):
    """Every case's arrays concatenated along the token axis, stored (not deflated):
    the C++ test reads it without zlib."""
    npz = {"step": np.array([c["step"] for c in cases], np.int32),
           "target_id": np.array([c["target_id"] for c in cases], np.int64),
           "num_agents": np.array([len(c["agent_ids"]) for c in cases], np.int32),
           "num_lanes": np.array([len(c["lane_ids"]) for c in cases], np.int32),
           "origin": np.stack([c["origin"] for c in cases]),
           "theta": np.concatenate([c["theta"] for c in cases]),
           "timestamp": np.concatenate([c["timestamp"] for c in cases])}
    for k in AGENT_KEYS + LANE_KEYS:
        npz[k] = np.concatenate([c[k] for c in cases])
    # (step, target) pairs where the official code fails for want of a lane.
    npz["no_lane_step"] = np.array([s for s, _ in no_lane], np.int32)
    npz["no_lane_target_id"] = np.array([t for _, t in no_lane], np.int64)
    np.savez(path, **npz)


def summary(cases, margins, counts, steps):
    return {
        "cases": len(cases), "steps": steps,
        "targets_per_step": {s: int(sum(1 for c in cases if c["step"] == s)) for s in steps},
        "agents_min_max": [min(n for n, _ in counts), max(n for n, _ in counts)],
        "lanes_min_max": [min(m for _, m in counts), max(m for _, m in counts)],
        "min_outlier_margin_m": min(margins),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--official-repo", default=os.environ.get("SHARP_OFFICIAL_REPO", "a-pru-sharp"))
    ap.add_argument("--av2-repo", default=os.environ.get("SHARP_AV2_API_REPO", "av2-api"))
    ap.add_argument("--scenario-dir", default=str(REPO_ROOT / "tests" / "data" / "av2" / SCENARIO_ID))
    ap.add_argument("--scenario-file", default=None, help="the project's scenario file (instead of scenario_world.json)")
    ap.add_argument("--out", default=str(REPO_ROOT / "tests" / "data" / "av2_preprocess_golden"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    sdir = Path(args.scenario_dir)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    world, tracks = tracks_from_world_json(sdir / "scenario_world.json")
    source = "scenario_world.json"
    sc = None
    if args.scenario_file:
        sc, tracks2 = tracks_from_scenario_file(Path(args.scenario_file))
        assert tracks2 == tracks, "scenario file and scenario_world.json disagree on the tracks"
        tracks, source = tracks2, Path(args.scenario_file).name
    map_json = json.loads((sdir / f"log_map_archive_{SCENARIO_ID}.json").read_text())

    with tempfile.TemporaryDirectory(prefix="sharp_official_") as tmpd:
        tmp = Path(tmpd)
        (tmp / "sharp").mkdir()
        (tmp / "av2").mkdir()
        (tmp / "data" / "val").mkdir(parents=True)
        mods = load_official(args.official_repo, args.av2_repo, tmp)

        _, cases, lanes64, margins, counts, no_lane = run_official(*mods, tmp, tracks, map_json, world["city_name"],
                                                          SPLIT_POINTS)
        world_cl = {ls["id"]: np.array(ls["centerline"])[:, :2] for ls in world["map"]["lane_segments"]}
        cl_mismatch = sum(int(not np.array_equal(cl, world_cl[i])) for i, cl in lanes64)
        if sc is not None:  # the project's importer computes the centerlines itself
            file_cl = {l.lane_id: np.array(l.centerline)[:, :2] for l in sc.lanes}
            file_mismatch = sum(int(not np.array_equal(cl, file_cl[i])) for i, cl in lanes64)
        save_cases(out / "goldens.npz", cases, no_lane)
        write_scene_txt(out / "scene.txt", tracks, lanes64)

        syn_steps = [10, 50]
        syn_tracks, syn_map = make_synthetic_scene()
        _, syn_cases, syn_lanes, syn_margins, syn_counts, syn_no_lane = run_official(*mods, tmp, syn_tracks, syn_map,
                                                                        "synthetic", syn_steps)
        save_cases(out / "synthetic_goldens.npz", syn_cases, syn_no_lane)
        write_scene_txt(out / "synthetic_scene.txt", syn_tracks, syn_lanes)
    write_torch_math_cases(out / "torch_math_cases.npz")

    info = {
        "official_commit": _git_rev(args.official_repo, "HEAD"),
        "av2_api_commit": _git_rev(args.av2_repo, AV2_TAG) + f" ({AV2_TAG})",
        "track_source": source,
        "torch": torch.__version__, "numpy": np.__version__, "python": platform.python_version(),
        "cpu_capability": _cpu_capability(),
        "blas": _blas(),
        "machine": platform.machine(),
        "real": dict(summary(cases, margins, counts, SPLIT_POINTS),
                     centerlines_differing_from_scenario_world_json=cl_mismatch, official_no_lane_failures=no_lane),
        **({"centerlines_differing_from_scenario_file": file_mismatch} if sc is not None else {}),
        "synthetic": dict(summary(syn_cases, syn_margins, syn_counts, syn_steps),
                          official_no_lane_failures=syn_no_lane),
    }
    (out / "provenance.json").write_text(json.dumps(info, indent=1) + "\n")
    print(json.dumps(info, indent=1))


if __name__ == "__main__":
    main()
