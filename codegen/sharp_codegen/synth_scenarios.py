"""Synthetic sharp-scenario files on a real map (docs/fleet_replay.md).

The lanes come from a real scenario file (e.g. the import of the AV2 test
scenario); the tracks are made up: each follows a path of lanes chained by
geometry (a lane continues into a lane that starts within 1.5 m of its end and
points the same way, +-45 degrees), with a speed profile of its own (cruising,
braking to a stop, starting from a stop, parked), and appears late or leaves
early. A scenario holds one focal track (present at every timestep), a few
scored tracks, optional unscored traffic and pedestrians, and an `AV` track.

Scenario k of seed s depends only on (s, k) and the map, not on how many are
written, so a run of 20 is the first 20 of a run of 200. Random numbers come
from Python's Mersenne Twister (`random.Random.random` only, stable across
Python versions); positions use math.sin/cos/hypot, so the files are
bit-identical on one machine and may differ in the last digit on another libm.
"""
import math
import os
import random
from dataclasses import dataclass
from typing import List, Sequence, Tuple

TIMESTEP_S = 0.1
LANE_POINTS = 20
MAX_TRACK_ID = 999_999


class SynthError(ValueError):
    pass


@dataclass
class Lane:
    lane_id: int
    lane_type: str
    is_intersection: bool
    points: List[Tuple[float, float, float]]  # as written in the map file (exact text round trip)
    text: List[str]                           # the lane's lines, copied verbatim


@dataclass
class BaseMap:
    city: str
    map_id: int
    lanes: List[Lane]


def read_map(path: str) -> BaseMap:
    """The header's city/map_id and the lane blocks of a sharp-scenario file."""
    with open(path, "r", encoding="ascii") as f:
        lines = f.read().split("\n")
    if not lines or lines[0] != "sharp-scenario 1":
        raise SynthError(f"{path}: not a sharp-scenario version 1 file")
    city = map_id = None
    i = 0
    while i < len(lines) and not lines[i].startswith("lanes "):
        key, _, val = lines[i].partition(" ")
        if key == "city":
            city = val
        elif key == "map_id":
            map_id = int(val)
        i += 1
    if i == len(lines) or city is None or map_id is None:
        raise SynthError(f"{path}: no city/map_id/lanes block")
    n = int(lines[i].split(" ")[1])
    i += 1
    lanes = []
    for _ in range(n):
        head = lines[i].split(" ")
        if head[0] != "lane" or int(head[4]) != LANE_POINTS:
            raise SynthError(f"{path}: line {i + 1}: expected a lane of {LANE_POINTS} points")
        pts = [tuple(float(v) for v in lines[i + 1 + k].split(" ")) for k in range(LANE_POINTS)]
        lanes.append(Lane(int(head[1]), head[2], head[3] == "1", pts, lines[i:i + 1 + LANE_POINTS]))
        i += 1 + LANE_POINTS
    if lines[i] != "end":
        raise SynthError(f"{path}: line {i + 1}: expected end")
    return BaseMap(city, map_id, lanes)


def _direction(p, q):
    return math.atan2(q[1] - p[1], q[0] - p[0])


def _angle_diff(a, b):
    d = (a - b + math.pi) % (2 * math.pi) - math.pi
    return abs(d)


def successors(lanes: Sequence[Lane]) -> List[List[int]]:
    """succ[i]: indices of the lanes that continue lane i (by geometry, sorted)."""
    succ = []
    for a in lanes:
        end, h_end = a.points[-1], _direction(a.points[-2], a.points[-1])
        nxt = []
        for j, b in enumerate(lanes):
            if b is a or b.lane_type != a.lane_type and "BIKE" in (a.lane_type, b.lane_type):
                continue
            if math.hypot(b.points[0][0] - end[0], b.points[0][1] - end[1]) < 1.5 and \
                    _angle_diff(_direction(b.points[0], b.points[1]), h_end) < math.pi / 4:
                nxt.append(j)
        succ.append(nxt)
    return succ


class _Rng:
    """Only Random.random(), so the stream is the same on every Python 3."""

    def __init__(self, seed: int):
        self.r = random.Random(seed)

    def u(self, lo=0.0, hi=1.0):
        return lo + (hi - lo) * self.r.random()

    def i(self, lo, hi):  # inclusive
        return lo + min(hi - lo, int(self.r.random() * (hi - lo + 1)))

    def pick(self, seq):
        return seq[self.i(0, len(seq) - 1)]

    def chance(self, p):
        return self.r.random() < p


def _lane_path(rng: _Rng, lanes, succ, start: int, length: float):
    """Polyline (x, y) along lane `start` and random successors, at least `length` m when the graph allows."""
    pts = [(p[0], p[1]) for p in lanes[start].points]
    cur, total = start, sum(math.hypot(pts[k + 1][0] - pts[k][0], pts[k + 1][1] - pts[k][1])
                            for k in range(len(pts) - 1))
    for _ in range(30):
        if total >= length or not succ[cur]:
            break
        cur = rng.pick(succ[cur])
        nxt = [(p[0], p[1]) for p in lanes[cur].points[1:]]
        for q in nxt:
            total += math.hypot(q[0] - pts[-1][0], q[1] - pts[-1][1])
            pts.append(q)
    return pts


def _along(pts, s):
    """Point and tangent heading at arc length s (clamped to the polyline)."""
    s = max(0.0, s)
    for k in range(len(pts) - 1):
        seg = math.hypot(pts[k + 1][0] - pts[k][0], pts[k + 1][1] - pts[k][1])
        if seg <= 0.0:
            continue
        if s <= seg or k == len(pts) - 2:
            f = min(1.0, s / seg)
            x = pts[k][0] + f * (pts[k + 1][0] - pts[k][0])
            y = pts[k][1] + f * (pts[k + 1][1] - pts[k][1])
            return x, y, _direction(pts[k], pts[k + 1]), s > seg
        s -= seg
    p = pts[-1]
    return p[0], p[1], 0.0, True


def _speeds(rng: _Rng, kind: str, n: int, vmax: float):
    """Speed per timestep (m/s) for a behaviour."""
    v = []
    if kind == "parked":
        return [0.0] * n
    if kind == "go":  # stands, then accelerates
        t0, a = rng.i(0, n // 2), rng.u(1.0, 3.0)
        return [min(vmax, max(0.0, (t - t0) * TIMESTEP_S * a)) for t in range(n)]
    v0 = rng.u(0.3, 1.0) * vmax
    if kind == "stop":  # cruises, then brakes to a standstill
        t0, a = rng.i(0, n - 1), rng.u(1.5, 4.0)
        return [max(0.0, v0 - max(0, t - t0) * TIMESTEP_S * a) for t in range(n)]
    dv = rng.u(-0.8, 0.8)  # cruise with a gentle constant acceleration
    for t in range(n):
        v.append(min(vmax, max(0.0, v0 + dv * t * TIMESTEP_S)))
    return v


def _trajectory(rng: _Rng, lanes, succ, lane_pool, kind, n, vmax, lateral):
    speeds = _speeds(rng, kind, n, vmax)
    dist = sum(speeds) * TIMESTEP_S + 5.0
    start = rng.pick(lane_pool)
    pts = _lane_path(rng, lanes, succ, start, dist)
    s = rng.u(0.0, 0.3) * math.hypot(pts[-1][0] - pts[0][0], pts[-1][1] - pts[0][1]) if kind != "go" else 0.0
    out, heading = [], None
    for t in range(n):
        x, y, h, off_end = _along(pts, s)
        v = 0.0 if off_end else speeds[t]
        if heading is None or v > 0.05:
            heading = h
        # A pedestrian walks beside the lane; everything wobbles a little.
        x += -math.sin(heading) * lateral + rng.u(-0.03, 0.03)
        y += math.cos(heading) * lateral + rng.u(-0.03, 0.03)
        out.append((x, y, heading, v * math.cos(heading), v * math.sin(heading)))
        s += v * TIMESTEP_S
    return out


_OTHER_KINDS = (("vehicle", 14.0, 0.0), ("vehicle", 14.0, 0.0), ("vehicle", 10.0, 0.0), ("bus", 10.0, 0.0),
                ("cyclist", 6.0, 0.0), ("motorcyclist", 14.0, 0.0), ("pedestrian", 1.6, 3.0),
                ("pedestrian", 1.4, -3.0), ("static", 0.0, 2.5))


def make_scenario(base: BaseMap, seed: int, index: int, timesteps=(30, 110), tracks=(2, 12), scored=(0, 2),
                  crop=(60.0, 150.0)) -> str:
    """The text of synthetic scenario `index` of `seed`."""
    rng = _Rng(seed * 1_000_003 + index)
    lanes = base.lanes
    succ = successors(lanes)
    n = rng.i(*timesteps)
    history = max(10, min(50, n - 10))
    vehicle_lanes = [i for i, l in enumerate(lanes) if l.lane_type != "BIKE"] or list(range(len(lanes)))
    ids = set()

    def new_id():
        while True:
            v = rng.i(1, MAX_TRACK_ID)
            if v not in ids:
                ids.add(v)
                return str(v)

    tracks_out = []  # (id, type, category, [(timestep, x, y, h, vx, vy)])

    def add(tid, otype, cat, states, t0=0, t1=None):
        t1 = n if t1 is None else t1
        tracks_out.append((tid, otype, cat, [(t,) + states[t] for t in range(t0, t1)]))

    focal_kind = rng.pick(("cruise", "cruise", "stop", "go"))
    focal = _trajectory(rng, lanes, succ, vehicle_lanes, focal_kind, n, rng.u(8.0, 16.0), 0.0)
    focal_id = new_id()
    add(focal_id, rng.pick(("vehicle", "vehicle", "vehicle", "bus")), 3, focal)
    scored_ids = []
    for _ in range(rng.i(*scored)):
        st = _trajectory(rng, lanes, succ, vehicle_lanes, rng.pick(("cruise", "stop", "go")), n, rng.u(6.0, 14.0), 0.0)
        tid = new_id()
        # Scored tracks mostly span the scenario; some join late or leave early (MA rows that come and go).
        t0 = 0 if rng.chance(0.7) else rng.i(1, max(1, n // 2))
        t1 = n if rng.chance(0.7) else rng.i(t0 + 1, n)
        add(tid, "vehicle", 2, st, t0, t1)
        scored_ids.append(tid)
    for _ in range(rng.i(*tracks)):
        otype, vmax, lateral = rng.pick(_OTHER_KINDS)
        kind = "parked" if otype == "static" or rng.chance(0.15) else rng.pick(("cruise", "stop", "go"))
        st = _trajectory(rng, lanes, succ, vehicle_lanes, kind, n, vmax, lateral)
        t0 = 0 if rng.chance(0.5) else rng.i(0, n - 1)
        t1 = n if rng.chance(0.5) else rng.i(t0 + 1, n)
        add(new_id(), otype, rng.pick((0, 1, 1)), st, t0, t1)
    has_av = rng.chance(0.7)
    if has_av:
        add("AV", "vehicle", 1, _trajectory(rng, lanes, succ, vehicle_lanes, "cruise", n, 12.0, 0.0))

    # The map around the focal track's start.
    radius = rng.u(*crop)
    fx, fy = focal[0][0], focal[0][1]
    kept = [l for l in lanes if any(math.hypot(p[0] - fx, p[1] - fy) <= radius for p in l.points)]

    # File order: by integer id, AV last (as av2-import writes AV2 scenarios).
    tracks_out.sort(key=lambda t: (t[0] == "AV", int(t[0]) if t[0] != "AV" else 0))
    scored_ids = [t[0] for t in tracks_out if t[0] in scored_ids]
    sid = f"synth-{seed}-{index:05d}"
    start_ns = 315_986_559_459_579_000 + index * 20_000_000_000
    out = ["sharp-scenario 1", f"scenario_id {sid}", f"city {base.city}", f"map_id {base.map_id}",
           f"num_timesteps {n}", f"num_history {history}", "timestep_s 0.1", f"start_timestamp_ns {start_ns}",
           f"end_timestamp_ns {start_ns + (n - 1) * 100_000_000}", f"focal_track {focal_id}",
           f"av_track {'AV' if has_av else '-'}", f"scored_tracks {len(scored_ids)}"]
    out += scored_ids
    out.append(f"tracks {len(tracks_out)}")
    for tid, otype, cat, states in tracks_out:
        out.append(f"track {tid} {otype} {cat} {len(states)}")
        for t, x, y, h, vx, vy in states:
            out.append(f"{t} {_f(x)} {_f(y)} {_f(h)} {_f(vx)} {_f(vy)}")
    out.append(f"lanes {len(kept)}")
    for l in kept:
        out += l.text
    out.append("end")
    return "\n".join(out) + "\n"


def _f(x: float) -> str:
    """Shortest round-trip decimal in the format's float syntax."""
    if not math.isfinite(x):
        raise SynthError(f"non-finite value {x}")
    if x == 0.0:
        return "-0" if math.copysign(1.0, x) < 0 else "0"
    r = repr(float(x))
    return r[:-2] if r.endswith(".0") else r


def write_scenarios(map_path: str, out_dir: str, count: int, seed: int = 0, first: int = 0, **kw) -> List[str]:
    """Writes scenarios first .. first+count-1 as OUT_DIR/<id>.scenario; returns the paths."""
    base = read_map(map_path)
    os.makedirs(out_dir, exist_ok=True)
    paths = []
    for k in range(first, first + count):
        text = make_scenario(base, seed, k, **kw)
        sid = text.split("\n", 2)[1].split(" ")[1]
        p = os.path.join(out_dir, sid + ".scenario")
        tmp = p + ".tmp"
        with open(tmp, "w", encoding="ascii", newline="\n") as f:
            f.write(text)
        os.replace(tmp, p)
        paths.append(p)
    return paths
