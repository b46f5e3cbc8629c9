"""Strict reader of the sharp-scenario text format, versions 1 and 2 (docs/scenario_format.md).

    sc = scenario_file.read("out.scenario")
    sc.tracks[0].x[3], sc.lanes[0].centerline[19]

Float64 values come back exactly as written (Python's float() of a shortest
round-trip decimal). Any deviation from the format raises ScenarioFormatError
with the line number.
"""
import re
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

FORMAT_NAME = "sharp-scenario"
FORMAT_VERSION = 1
FORMAT_VERSIONS = (1, 2)  # 2: a `dataset` line after the magic (av2, av1, nuscenes)
DATASETS = ("av2", "av1", "nuscenes")
AV1_OBJECT_TYPES = ("AGENT", "AV", "OTHERS")
MAX_LINE = 255
OBJECT_TYPES = ("vehicle", "pedestrian", "motorcyclist", "cyclist", "bus", "static",
                "background", "construction", "riderless_bicycle", "unknown")
LANE_TYPES = ("VEHICLE", "BIKE", "BUS")
CATEGORY_NAMES = ("TRACK_FRAGMENT", "UNSCORED_TRACK", "SCORED_TRACK", "FOCAL_TRACK")
AV_TRACK_ID = "AV"

_FLOAT = re.compile(r"-?[0-9]+(?:\.[0-9]+)?(?:[eE][-+]?[0-9]+)?\Z")
_UINT = re.compile(r"(?:0|[1-9][0-9]*)\Z")
_TOKEN = re.compile(r"[!-~]{1,64}\Z")
_TRACK_ID = re.compile(r"(?:AV|0|[1-9][0-9]{0,18})\Z")


class ScenarioFormatError(ValueError):
    pass


@dataclass
class Track:
    track_id: str
    object_type: str
    category: int
    timesteps: List[int] = field(default_factory=list)
    x: List[float] = field(default_factory=list)
    y: List[float] = field(default_factory=list)
    heading: List[float] = field(default_factory=list)
    vx: List[float] = field(default_factory=list)
    vy: List[float] = field(default_factory=list)

    @property
    def int_id(self) -> int:
        return track_int_id(self.track_id)


@dataclass
class Lane:
    lane_id: int
    lane_type: str
    is_intersection: bool
    centerline: List[Tuple[float, float, float]] = field(default_factory=list)


@dataclass
class Scenario:
    version: int
    dataset: str
    scenario_id: str
    city: str
    map_id: int
    num_timesteps: int
    num_history: int
    timestep_s: float
    start_timestamp_ns: float
    end_timestamp_ns: float
    focal_track_id: str
    av_track_id: Optional[str]
    scored_track_ids: List[str]
    tracks: List[Track]
    lanes: List[Lane]


def track_int_id(track_id: str) -> int:
    """AV2 track id -> the model's int64 id: int(track_id), 0 for "AV"."""
    return 0 if track_id == AV_TRACK_ID else int(track_id)


class _Lines:
    def __init__(self, text: str, name: str):
        if not text.endswith("\n"):
            raise ScenarioFormatError(f"{name}: does not end with a newline (truncated?)")
        self.lines = text[:-1].split("\n")
        self.i = 0
        self.name = name

    def err(self, msg):
        raise ScenarioFormatError(f"{self.name}:{self.i}: {msg}")

    def next(self) -> List[str]:
        if self.i >= len(self.lines):
            self.i += 1
            self.err("unexpected end of file")
        s = self.lines[self.i]
        self.i += 1
        if len(s) > MAX_LINE:
            self.err(f"line longer than {MAX_LINE} characters")
        if not s or s != s.strip() or "  " in s or "\t" in s or "\r" in s:
            self.err("empty line or stray whitespace")
        return s.split(" ")

    def fields(self, key: str, n: int) -> List[str]:
        f = self.next()
        if f[0] != key or len(f) != n + 1:
            self.err(f"expected '{key}' with {n} value(s), got {' '.join(f)!r}")
        return f[1:]

    def uint(self, s: str, what: str) -> int:
        if not _UINT.match(s):
            self.err(f"{what}: {s!r} is not an unsigned integer")
        return int(s)

    def flt(self, s: str, what: str) -> float:
        if not _FLOAT.match(s):
            self.err(f"{what}: {s!r} is not a decimal number")
        return float(s)

    def token(self, s: str, what: str) -> str:
        if not _TOKEN.match(s):
            self.err(f"{what}: {s!r} is not a token")
        return s

    def track_id(self, s: str, what: str) -> str:
        if not _TRACK_ID.match(s) or int(s if s != AV_TRACK_ID else "0") >= 2 ** 63:
            self.err(f"{what}: {s!r} is not a track id")
        return s


def parse(text: str, name: str = "<scenario>") -> Scenario:
    r = _Lines(text, name)
    f = r.next()
    if f not in ([FORMAT_NAME, str(v)] for v in FORMAT_VERSIONS):
        r.err(f"expected first line '{FORMAT_NAME} 1' or '{FORMAT_NAME} 2', got {' '.join(f)!r}")
    version = int(f[1])
    dataset = "av2"
    if version == 2:
        dataset = r.fields("dataset", 1)[0]
        if dataset not in DATASETS:
            r.err(f"unknown dataset {dataset!r}")
    scenario_id = r.token(r.fields("scenario_id", 1)[0], "scenario_id")
    city = r.token(r.fields("city", 1)[0], "city")
    map_id = r.uint(r.fields("map_id", 1)[0], "map_id")
    num_timesteps = r.uint(r.fields("num_timesteps", 1)[0], "num_timesteps")
    num_history = r.uint(r.fields("num_history", 1)[0], "num_history")
    if not 1 <= num_history < num_timesteps:
        r.err("num_history must be in 1 .. num_timesteps-1")
    timestep_s = r.flt(r.fields("timestep_s", 1)[0], "timestep_s")
    if not timestep_s > 0:
        r.err("timestep_s must be positive")
    start_ts = r.flt(r.fields("start_timestamp_ns", 1)[0], "start_timestamp_ns")
    end_ts = r.flt(r.fields("end_timestamp_ns", 1)[0], "end_timestamp_ns")
    focal = r.track_id(r.fields("focal_track", 1)[0], "focal_track")
    av = r.fields("av_track", 1)[0]
    av = None if av == "-" else r.track_id(av, "av_track")
    n_scored = r.uint(r.fields("scored_tracks", 1)[0], "scored_tracks")
    scored = []
    for _ in range(n_scored):
        f = r.next()
        if len(f) != 1:
            r.err("expected one scored track id")
        scored.append(r.track_id(f[0], "scored track"))

    n_tracks = r.uint(r.fields("tracks", 1)[0], "tracks")
    tracks: List[Track] = []
    seen = set()
    for _ in range(n_tracks):
        tid, otype, cat, n = r.fields("track", 4)
        r.track_id(tid, "track id")
        if track_int_id(tid) in seen:
            r.err(f"duplicate track id {tid}")
        seen.add(track_int_id(tid))
        if (dataset == "av2" and otype not in OBJECT_TYPES) or (dataset == "av1" and otype not in AV1_OBJECT_TYPES):
            r.err(f"unknown object type {otype!r}")  # nuscenes: any token (a category name)
        cat = r.uint(cat, "category")
        if cat > 3:
            r.err("category must be 0..3")
        n = r.uint(n, "num_states")
        if not 1 <= n <= num_timesteps:
            r.err("num_states must be in 1 .. num_timesteps")
        t = Track(tid, otype, cat)
        for _ in range(n):
            f = r.next()
            if len(f) != 6:
                r.err("expected 'timestep x y heading vx vy'")
            ts = r.uint(f[0], "timestep")
            if ts >= num_timesteps or (t.timesteps and ts <= t.timesteps[-1]):
                r.err("timesteps must increase and stay below num_timesteps")
            t.timesteps.append(ts)
            for lst, s in zip((t.x, t.y, t.heading, t.vx, t.vy), f[1:]):
                lst.append(r.flt(s, "state value"))
        tracks.append(t)

    n_lanes = r.uint(r.fields("lanes", 1)[0], "lanes")
    lanes: List[Lane] = []
    lane_ids = set()
    for _ in range(n_lanes):
        lid, ltype, inter, n = r.fields("lane", 4)
        lid = r.uint(lid, "lane id")
        if lid in lane_ids:
            r.err(f"duplicate lane id {lid}")
        lane_ids.add(lid)
        if ltype not in LANE_TYPES:
            r.err(f"unknown lane type {ltype!r}")
        if inter not in ("0", "1"):
            r.err("is_intersection must be 0 or 1")
        n = r.uint(n, "num_points")
        if n < 2:
            r.err("a lane needs at least 2 centerline points")
        lane = Lane(lid, ltype, inter == "1")
        for _ in range(n):
            f = r.next()
            if len(f) != 3:
                r.err("expected 'x y z'")
            lane.centerline.append(tuple(r.flt(s, "centerline value") for s in f))
        lanes.append(lane)

    if r.next() != ["end"]:
        r.err("expected 'end'")
    if r.i != len(r.lines):
        r.i += 1
        r.err("data after 'end'")

    by_id = {t.track_id: t for t in tracks}
    if focal not in by_id:
        raise ScenarioFormatError(f"{name}: focal track {focal} is not among the tracks")
    if av is not None and av not in by_id:
        raise ScenarioFormatError(f"{name}: av track {av} is not among the tracks")
    for s in scored:
        if s not in by_id:
            raise ScenarioFormatError(f"{name}: scored track {s} is not among the tracks")
    return Scenario(version, dataset, scenario_id, city, map_id, num_timesteps, num_history, timestep_s,
                    start_ts, end_ts, focal, av, scored, tracks, lanes)


def read(path: str) -> Scenario:
    with open(path, "rb") as fh:
        data = fh.read()
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError as e:
        raise ScenarioFormatError(f"{path}: not ASCII ({e})") from None
    return parse(text, path)
