"""One sharp_wcet CSV as a `Run`: its header fields, its step series, its block rows.

The format (docs/wcet.md): `# key: value` header lines, then the CSV header
`sample,kind,block,row,stream,worker,wall_ns,cpu_ns,cycles,status`, then one
`kind=step` row per step and one `kind=block` row per timed-block occurrence.
Anything that does not follow it raises `RunFormatError`: an analysis of a
misread file would be evidence of nothing, so the reader refuses rather than
guesses.
"""
import csv
import hashlib
import os
from dataclasses import dataclass, field
from typing import Dict, List

import numpy as np

TOOL = "sharp_wcet 1"
COLUMNS = ["sample", "kind", "block", "row", "stream", "worker", "wall_ns", "cpu_ns", "cycles", "status"]
HEADER_KEYS = ["tool", "machine", "kernel_set", "engine", "preset", "targets", "samples", "mode",
               "corunner", "cpu", "rt", "build_fingerprint", "weights", "clock"]
OK = "kOk"
# The engine's TimedBlock order (core/sharp/timing_hook.h): tables and plots follow it.
BLOCK_ORDER = ["kWorldStep", "kPrepareScene", "kPreprocessTarget", "kTargetBatch", "kWorldFrame",
               "kModelStep", "kEncoders", "kTargetCentricEncoder", "kContextStreamer", "kSceneEncoder",
               "kMultimodalDecoder", "kAuxiliaryPredictor", "kTrajectoryRelay", "kOutputs",
               "kConsistencyModule"]


class RunFormatError(ValueError):
    """The file is not a sharp_wcet CSV of the version this reader knows."""


@dataclass
class Run:
    """A measured run. Step arrays are ordered by sample; only kOk steps are analysed."""
    path: str
    sha256: str
    header: Dict[str, str]
    sample: np.ndarray          # int64, the kOk steps' sample numbers, in order
    wall_ns: np.ndarray         # float64, per kOk step
    cpu_ns: np.ndarray          # float64, NaN where the tool left it empty
    cycles: np.ndarray          # float64, NaN where empty
    not_ok: Dict[str, int]      # status -> count of refused steps (left out of the analysis)
    blocks: Dict[str, List[tuple]] = field(default_factory=dict)  # name -> [(sample, wall_ns)]

    @property
    def name(self) -> str:
        return os.path.splitext(os.path.basename(self.path))[0]

    def label(self) -> str:
        """A short description of the set-up, for tables and plot legends."""
        h = self.header
        return (f"{h.get('engine', '?')} {h.get('preset', '?')}, {h.get('targets', '?')} targets, "
                f"{h.get('mode', '?')}, co-runner {h.get('corunner', '?')}")


def _split_header(lines):
    """Header fields of the leading `# key: value` lines; the index of the first other line."""
    header = {}
    i = 0
    while i < len(lines) and lines[i].startswith("#"):
        key, sep, value = lines[i][1:].partition(":")
        if not sep or not key.strip():
            raise RunFormatError(f"line {i + 1}: header line is not '# key: value'")
        header[key.strip()] = value.strip()
        i += 1
    if header.get("tool") != TOOL:
        raise RunFormatError(f"header 'tool' is {header.get('tool')!r}, expected {TOOL!r}")
    return header, i


def _number(text, line, column, integer=False, empty_ok=False):
    if text == "" and empty_ok:
        return float("nan")
    try:
        return int(text) if integer else float(text)
    except ValueError:
        raise RunFormatError(f"line {line}: column {column} is {text!r}, not a number") from None


def _rows(lines, first):
    """Yield (line number, dict) per data row, after checking the CSV header line."""
    if first >= len(lines) or lines[first].strip().split(",") != COLUMNS:
        raise RunFormatError(f"line {first + 1}: expected the CSV header {','.join(COLUMNS)}")
    for n, cells in enumerate(csv.reader(lines[first + 1:]), start=first + 2):
        if not cells:
            continue
        if len(cells) != len(COLUMNS):
            raise RunFormatError(f"line {n}: {len(cells)} columns, expected {len(COLUMNS)}")
        yield n, dict(zip(COLUMNS, cells))


def _collect(lines, first):
    """Step tuples and block occurrences of the data rows."""
    steps, blocks = [], {}
    for n, r in _rows(lines, first):
        sample = _number(r["sample"], n, "sample", integer=True)
        wall = _number(r["wall_ns"], n, "wall_ns")
        if not wall >= 0:
            raise RunFormatError(f"line {n}: wall_ns {r['wall_ns']!r} is negative or not finite")
        if r["kind"] == "step":
            steps.append((sample, wall, _number(r["cpu_ns"], n, "cpu_ns", empty_ok=True),
                          _number(r["cycles"], n, "cycles", empty_ok=True), r["status"]))
        elif r["kind"] == "block":
            for c in ("row", "stream", "worker"):
                _number(r[c], n, c, integer=True)
            blocks.setdefault(r["block"], []).append((sample, wall))
        else:
            raise RunFormatError(f"line {n}: kind {r['kind']!r} is neither 'step' nor 'block'")
    return steps, blocks


def read_run(path: str) -> Run:
    """Read and check one CSV. Raises OSError (unreadable) or RunFormatError (malformed)."""
    with open(path, "rb") as f:
        raw = f.read()
    try:
        lines = raw.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        raise RunFormatError("not UTF-8 text") from None
    header, first = _split_header(lines)
    steps, blocks = _collect(lines, first)
    ok = sorted((s for s in steps if s[4] == OK), key=lambda s: s[0])
    if len(ok) < 2:
        raise RunFormatError(f"{len(ok)} step rows with status {OK}; need at least 2")
    if len({s[0] for s in steps}) != len(steps):
        raise RunFormatError("two step rows share a sample number")
    not_ok = {}
    for s in steps:
        if s[4] != OK:
            not_ok[s[4]] = not_ok.get(s[4], 0) + 1
    cols = list(zip(*ok))
    return Run(path=path, sha256=hashlib.sha256(raw).hexdigest(), header=header,
               sample=np.array(cols[0], dtype=np.int64), wall_ns=np.array(cols[1], dtype=float),
               cpu_ns=np.array(cols[2], dtype=float), cycles=np.array(cols[3], dtype=float),
               not_ok=not_ok, blocks=blocks)


def block_names(run: Run) -> List[str]:
    """The run's block names, engine order first, unknown names after them sorted."""
    known = [b for b in BLOCK_ORDER if b in run.blocks]
    return known + sorted(b for b in run.blocks if b not in BLOCK_ORDER)


def block_per_step(run: Run, name: str) -> np.ndarray:
    """Per kOk step, the sum of the block's occurrences in that step (0 where it did not run)."""
    index = {int(s): i for i, s in enumerate(run.sample)}
    sums = np.zeros(len(run.sample))
    for sample, wall in run.blocks.get(name, []):
        i = index.get(sample)
        if i is not None:
            sums[i] += wall
    return sums


def block_occurrences(run: Run, name: str) -> np.ndarray:
    """Every occurrence's wall time of the block, in kOk steps only."""
    keep = set(int(s) for s in run.sample)
    return np.array([w for s, w in run.blocks.get(name, []) if s in keep], dtype=float)
