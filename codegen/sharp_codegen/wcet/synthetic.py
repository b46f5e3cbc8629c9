"""Synthetic sharp_wcet CSVs with realistic structure, for tests and the sample report.

Until a run on the target exists, the report's code paths need data shaped
like the tool's: step times from a chosen law (Gumbel and log-normal i.i.d.,
an AR(1) series whose autocorrelation the i.i.d. tests must catch, or
regimes: a slow state lasting hundreds of steps, like a shared host's vCPU) and
block rows nested inside each step the way the engines mark them
(docs/integration.md section 3). Every file says `machine: synthetic`, so a
synthetic report can never pass for a measured one.

    PYTHONPATH=codegen /usr/bin/python3 -m sharp_codegen.wcet.synthetic OUT.csv [options]
"""
import argparse
import sys

import numpy as np

from .runs import COLUMNS, TOOL

# Shares of one model step per stage (sum 1), roughly those of the AV2 streaming step.
MODEL_STAGES = [("kEncoders", 0.14), ("kTargetCentricEncoder", 0.06), ("kContextStreamer", 0.22),
                ("kSceneEncoder", 0.24), ("kMultimodalDecoder", 0.24), ("kAuxiliaryPredictor", 0.03),
                ("kTrajectoryRelay", 0.05), ("kOutputs", 0.02)]


REGIME_DWELL = 300    # regimes: mean steps in a state
REGIME_SHIFT = 20.0   # regimes: the slow state's offset, in scales


def step_times(rng, n, law, loc_ms, scale_ms, phi):
    """n step wall times in ns. Gumbel/log-normal are i.i.d.; ar1 is loc + AR(1) noise;
    regimes is Gumbel plus REGIME_SHIFT scales while a two-state chain is in its slow state."""
    if law == "gumbel":
        ms = rng.gumbel(loc_ms, scale_ms, n)
    elif law == "lognormal":
        ms = loc_ms * np.exp(rng.normal(0.0, scale_ms / loc_ms, n))
    elif law == "ar1":
        e = rng.normal(0.0, scale_ms * np.sqrt(1.0 - phi * phi), n)
        x = np.empty(n)
        x[0] = rng.normal(0.0, scale_ms)
        for i in range(1, n):
            x[i] = phi * x[i - 1] + e[i]
        ms = loc_ms + x
    elif law == "regimes":
        flips = rng.random(n) < 1.0 / REGIME_DWELL
        slow = (np.cumsum(flips) + int(rng.integers(2))) % 2
        ms = rng.gumbel(loc_ms, scale_ms, n) + REGIME_SHIFT * scale_ms * slow
    else:
        raise ValueError(f"unknown law {law!r}")
    return np.maximum(ms, 0.1 * loc_ms) * 1e6


def _model_rows(rng, budget, row, stream, worker):
    """One kModelStep and its stages, filling `budget` ns (stages jittered, sum <= budget)."""
    rows = [("kModelStep", row, stream, worker, budget)]
    shares = np.array([s for _, s in MODEL_STAGES]) * rng.uniform(0.95, 1.0, len(MODEL_STAGES))
    rows += [(name, row, stream, worker, budget * sh) for (name, _), sh in zip(MODEL_STAGES, shares)]
    return rows


def world_blocks(rng, total, targets, workers=1):
    """The WorldEngine's blocks of one step of `total` ns: prepare, per-target pre/post, one batch."""
    rows = [("kWorldStep", -1, -1, 0, total), ("kPrepareScene", -1, -1, 0, 0.02 * total)]
    rows += [("kPreprocessTarget", r, -1, 0, 0.03 * total / targets) for r in range(targets)]
    batch = 0.93 * total
    rows.append(("kTargetBatch", -1, -1, 0, batch))
    per_worker = -(-targets // workers)
    for r in range(targets):
        rows += _model_rows(rng, 0.99 * batch / per_worker, r, r, r % workers)
    rows += [("kWorldFrame", r, -1, 0, 0.01 * total / targets) for r in range(targets)]
    return rows


def ma_blocks(rng, total, targets):
    """The MultiAgentWorldEngine's blocks of one step: prepare, per-row model steps, consistency."""
    rows = [("kWorldStep", -1, -1, 0, total), ("kPrepareScene", -1, -1, 0, 0.02 * total)]
    for r in range(targets):
        rows += _model_rows(rng, 0.9 * total / targets, r, r, 0)
    rows.append(("kConsistencyModule", -1, -1, 0, 0.05 * total))
    return rows


def header_lines(a):
    """The tool's header fields, with `machine: synthetic` marking the file as made up."""
    fields = [("tool", TOOL), ("machine", "synthetic"), ("kernel_set", "synthetic"), ("engine", a.engine),
              ("preset", a.preset), ("targets", a.targets), ("samples", a.samples), ("mode", a.mode),
              ("corunner", a.corunner), ("cpu", "synthetic"), ("rt", "none"),
              ("build_fingerprint", "synthetic"), ("weights", "synthetic"),
              ("clock", f"synthetic ({a.law}, seed {a.seed})")]
    return [f"# {k}: {v}" for k, v in fields]


def rows_of(a):
    """All CSV lines of a synthetic run."""
    rng = np.random.default_rng(a.seed)
    lines = header_lines(a) + [",".join(COLUMNS)]
    for s, total in enumerate(step_times(rng, a.samples, a.law, a.loc_ms, a.scale_ms, a.phi)):
        total = float(np.rint(total))
        cpu = int(total * rng.uniform(0.97, 1.0))
        lines.append(f"{s},step,step,-1,-1,0,{int(total)},{cpu},{int(total * 2.5)},kOk")
        blocks = ma_blocks(rng, total, a.targets) if a.engine == "ma" else world_blocks(rng, total, a.targets)
        lines += [f"{s},block,{b},{r},{st},{w},{int(t)},,," for b, r, st, w, t in blocks]
    return lines


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="python3 -m sharp_codegen.wcet.synthetic",
                                 description="Write a synthetic sharp_wcet CSV (machine: synthetic).")
    ap.add_argument("out")
    ap.add_argument("--law", choices=["gumbel", "lognormal", "ar1", "regimes"], default="gumbel")
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--loc-ms", type=float, default=30.0,
                    help="location (Gumbel, regimes' fast state), median (log-normal), mean (ar1)")
    ap.add_argument("--scale-ms", type=float, default=0.5,
                    help="scale (Gumbel, regimes), sigma in ms (log-normal, ar1)")
    ap.add_argument("--phi", type=float, default=0.9, help="AR(1) coefficient (law ar1)")
    ap.add_argument("--engine", choices=["world", "ma"], default="world")
    ap.add_argument("--preset", choices=["av2", "av1", "nus"], default="av2")
    ap.add_argument("--targets", type=int, default=1)
    ap.add_argument("--mode", choices=["warm", "cold"], default="warm")
    ap.add_argument("--corunner", choices=["none", "stress-ng", "builtin"], default="none")
    a = ap.parse_args(argv)
    if a.samples < 1 or a.targets < 1 or a.loc_ms <= 0 or a.scale_ms <= 0 or not -1 < a.phi < 1:
        ap.error("need --samples, --targets >= 1, --loc-ms, --scale-ms > 0, -1 < --phi < 1")
    return a


def write(argv):
    """Write the CSV an argument list describes (the same arguments give the same bytes)."""
    a = parse_args(argv)
    with open(a.out, "w", encoding="utf-8") as f:
        f.write("\n".join(rows_of(a)) + "\n")
    return a.out


if __name__ == "__main__":
    write(sys.argv[1:])
    sys.exit(0)
