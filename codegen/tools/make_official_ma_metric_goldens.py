#!/usr/bin/python3
"""Goldens of the OFFICIAL multi-agent metric code (src/metrics/ of github.com/a-pru/sharp).

Not run in CI: it needs the bare mirror of the official repository. Usage:

    /usr/bin/python3 codegen/tools/make_official_ma_metric_goldens.py \
        [--mirror CLONE_OF_a-pru/sharp] [--out tests/data/official_golden_ma/metrics]

What it does:
  1. exports the official `src/metrics/` (git archive HEAD) to a temporary
     directory outside this repository and imports avg_min_ade.py,
     avg_min_fde.py, actor_mr.py and avg_brier_min_fde.py from there; nothing
     of it is copied into the repo;
  2. stubs `torchmetrics.Metric` with the semantics torchmetrics 0.10 (the
     official requirements.txt pin) gives these metrics: add_state keeps a
     default and an attribute, update() adds into the attribute, calling the
     metric (forward, full_state_update=False) computes the value of THIS call
     alone and then adds its states to the accumulated ones (dist_reduce_fx
     "sum"), compute() = the metric's own compute on the accumulated states;
  3. builds scenes that exercise the formulas' corners (K = 6 worlds, R = 1..8
     rows, invalid rows holding garbage, horizons 60 and 100 with y_hat of 100
     points, exact ties between worlds where the first world must win, misses
     just above / below / exactly at 2 m, large pi logits, a Brier term that
     changes the chosen world, a target with the official (0, 0) future);
  4. calls the metrics exactly as StreamLightningModule.validation_step does
     (pl_modules.py: scene_out["y_hat"][:, :, :, :gt_len], target and
     scored_mask = getScenario's padded target and x_key_valid_mask), once per
     scene (a validation batch of one scene) and once per padded batch of
     several scenes (as a 32-scene validation batch is), keeping accumulated
     states across calls;
  5. writes, uncompressed (np.savez, read by tests/cpp/support/npy_lite.h):
     scene_<i>.npz  inputs y_hat (K,R,100,2) f4, pi (K,) f4, target (R,H,2) f4,
                    scored (R,) bool; official per-scene values (forward of a
                    one-scene batch) avg_min_ade, avg_min_fde, actor_mr,
                    avg_brier_min_fde (f4 scalars) and the ActorMR states
                    actor_mr_missed, actor_mr_agents (i8);
     accumulated.npz
                    seq_*: compute() after one call per scene, in scene order;
                    seq_lightning_*: the mean of those per-call values (what
                    Lightning logs with on_epoch=True, batch_size=1: the number
                    eval.py prints when a validation batch holds one scene);
                    batch_scenes (B,) i4: scene index per batch position, -1 pad,
                    batch_*: forward value of each padded batch call, and
                    batched_*: compute() after all batch calls;
     meta.json      scene names, horizons, the official commit.

Float32 throughout, as the official code runs (float64 only in its softmax).
"""
import argparse
import io
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import types

import numpy as np
import torch

# A local clone of the official repository (github.com/a-pru/sharp).
DEFAULT_MIRROR = os.environ.get("SHARP_OFFICIAL_REPO", "a-pru-sharp")
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_OUT = os.path.join(REPO, "tests", "data", "official_golden_ma", "metrics")
K, T_F = 6, 100
METRICS = (("avg_min_ade", "avg_min_ade", "AvgMinADE"), ("avg_min_fde", "avg_min_fde", "AvgMinFDE"),
           ("actor_mr", "actor_mr", "ActorMR"), ("avg_brier_min_fde", "avg_brier_min_fde", "AvgBrierMinFDE"))


def stub_torchmetrics():
    """torchmetrics.Metric as 0.10 behaves for sum-reduced states (the only kind these metrics use)."""
    tm = types.ModuleType("torchmetrics")

    class Metric:
        def __init__(self, **_):
            self._defaults = {}

        def add_state(self, name, default, dist_reduce_fx=None):
            assert dist_reduce_fx == "sum", name   # all four official metrics sum their states
            self._defaults[name] = default.clone()
            setattr(self, name, default.clone())

        def reset(self):
            for name, default in self._defaults.items():
                setattr(self, name, default.clone())

        def __call__(self, *args, **kwargs):
            # forward with full_state_update=False: the value of this call alone, then
            # accumulated = accumulated + this call's states.
            accumulated = {n: getattr(self, n) for n in self._defaults}
            self.reset()
            self.update(*args, **kwargs)
            value = self.compute()
            for n in self._defaults:
                setattr(self, n, accumulated[n] + getattr(self, n))
            return value

    tm.Metric = Metric
    sys.modules["torchmetrics"] = tm


def load_official(mirror: str, dest: str):
    data = subprocess.run(["git", "-C", mirror, "archive", "HEAD", "src/metrics"], check=True,
                          capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(dest)
    stub_torchmetrics()
    sys.path.insert(0, os.path.join(dest, "src", "metrics"))   # the four files, without the package __init__
    import avg_min_ade, avg_min_fde, actor_mr, avg_brier_min_fde  # noqa: E401
    return {"avg_min_ade": avg_min_ade.AvgMinADE, "avg_min_fde": avg_min_fde.AvgMinFDE,
            "actor_mr": actor_mr.ActorMR, "avg_brier_min_fde": avg_brier_min_fde.AvgBrierMinFDE}


# ---------------------------------------------------------------------------------------------
# Scenes. Row r's target is a smooth track in its own frame; world k's trajectory of row r is the
# target plus an error. Exact cases use binary fractions so float32 and float64 agree bit for bit.

def smooth_track(rng, h, scale=1.0):
    v = rng.uniform(0.0, 15.0) * scale
    heading = rng.uniform(-0.4, 0.4)
    curv = rng.uniform(-0.01, 0.01)
    ang = heading + curv * np.arange(1, h + 1)
    return np.stack([np.cumsum(v * 0.1 * np.cos(ang)), np.cumsum(v * 0.1 * np.sin(ang))], -1)


def dyadic(x, bits=6):
    return np.round(np.asarray(x) * 2 ** bits) / 2 ** bits


def random_scene(rng, r, h, invalid=(), garbage=500.0, err=3.0):
    target = np.stack([smooth_track(rng, h) for _ in range(r)]).astype(np.float32)
    y = np.zeros((K, r, T_F, 2), np.float32)
    for k in range(K):
        for i in range(r):
            drift = rng.normal(0, err, 2) * np.linspace(0, 1, T_F)[:, None] ** 1.5
            base = np.concatenate([target[i], target[i, -1:] + np.zeros((T_F - h, 2))], 0) if h < T_F else target[i]
            y[k, i] = base + drift + rng.normal(0, 0.1, (T_F, 2))
    if h < T_F:   # points past the horizon must not matter
        y[:, :, h:] = garbage
    scored = np.ones(r, bool)
    for i in invalid:
        scored[i] = False
        y[:, i] = garbage + rng.normal(0, 50, (K, T_F, 2))
        target[i] = -garbage
    pi = rng.normal(0, 1.5, K).astype(np.float32)
    return y, pi, target, scored


def exact_scene(row_errors, h, pi, rng):
    """World k, row r: the target shifted along x by row_errors[k][r] (dyadic) at every step."""
    errors = np.asarray(row_errors, np.float64)
    r = errors.shape[1]
    target = dyadic(np.stack([smooth_track(rng, h) for _ in range(r)])).astype(np.float32)
    y = np.full((K, r, T_F, 2), 777.0, np.float32)
    for k in range(K):
        for i in range(r):
            y[k, i, :h] = target[i]
            y[k, i, :h, 0] += np.float32(errors[k, i])
    return y, np.asarray(pi, np.float32), target, np.ones(r, bool)


def build_scenes(rng):
    scenes = []

    def add(name, scene):
        scenes.append((name, scene))

    add("one_row_h60", random_scene(rng, 1, 60))
    add("three_rows_h100", random_scene(rng, 3, 100))
    add("invalid_rows_h60", random_scene(rng, 5, 60, invalid=(1, 3)))
    y, pi, t, s = random_scene(rng, 8, 100, invalid=(7,))
    y[:, 7], t[7] = 0.0, 0.0          # a padded row as getScenario pads (zeros, not scored)
    add("eight_rows_padded_h100", (y, pi, t, s))
    # World 0 and world 2 tie exactly (average endpoint error 2.0 m); world 0 comes first and
    # misses 2 agents, world 2 would miss 1.
    errs = [[2.25, 2.25, 1.5], [3.0, 3.0, 3.0], [0.5, 0.5, 5.0], [4.0, 1.0, 4.0], [2.5, 2.5, 2.5], [6, 6, 6]]
    add("tie_first_world_h60", exact_scene(errs, 60, [0.1, 0.0, -0.3, 0.2, 0.0, 0.5], rng))
    errs = [errs[3], errs[2], errs[1], errs[0], errs[4], errs[5]]     # now the 1-miss world is first
    add("tie_reversed_h100", exact_scene(errs, 100, [0.1, 0.0, -0.3, 0.2, 0.0, 0.5], rng))
    # Best world's endpoint errors just above / below 2 m and exactly 2 m (exactly 2 is no miss).
    errs = [[2.001, 1.999, 2.0001, 1.9999, 2.0], [5, 5, 5, 5, 5], [3, 3, 3, 3, 3], [2.5] * 5, [9] * 5, [4] * 5]
    y, pi, t, s = exact_scene(errs, 60, rng.normal(0, 1, K), rng)
    # Row 0's near-threshold error on a diagonal, so its norm is not a plain subtraction.
    c = np.float32(np.sqrt(0.5))
    y[0, 0, :60] = t[0] + np.float32(2.001) * c
    add("miss_threshold_h60", (y, pi, t, s))
    # Large logits: softmax saturates; the lowest-FDE world has probability ~0, so the Brier
    # term moves avgBrierMinFDE to another world.
    errs = [[1.0, 1.0], [1.25, 1.25], [3.0, 3.0], [4.0, 4.0], [1.5, 1.5], [6.0, 6.0]]
    add("large_logits_h100", exact_scene(errs, 100, [-60.0, 87.75, 84.5, -1000.0, 30.0, 85.0], rng))
    y, pi, t, s = random_scene(rng, 6, 60, err=6.0)
    pi = np.float32([200.0, -200.0, 0.0, 199.9, 3.0, -7.0])
    add("large_logits_random_h60", (y, pi, t, s))
    # The official target of a track that ends early: (0, 0) for the missing future steps.
    y, pi, t, s = random_scene(rng, 4, 100, invalid=(2,))
    t[1, 70:] = 0.0
    t[3, 95:] = 0.0
    add("missing_future_h100", (y, pi, t, s))
    # Two worlds identical (duplicated modes), best among them: first copy wins, same value.
    y, pi, t, s = random_scene(rng, 7, 60, invalid=(0, 5), err=1.0)
    y[1, s, :60] = t[s] + np.float32(0.05)
    y[4] = y[1]
    pi[4] = pi[1]
    add("duplicate_worlds_h60", (y, pi, t, s))
    add("two_rows_h100", random_scene(rng, 2, 100, err=0.8))
    return scenes


# ---------------------------------------------------------------------------------------------

def call(metric, ys, pis, targets, scoreds):
    """One validation_step metric call on a padded batch of scenes (getScenario's layout)."""
    n = max(t.shape[0] for t in targets)
    h = targets[0].shape[1]
    b = len(targets)
    y = np.zeros((b, K, n, T_F, 2), np.float32)
    tg = np.zeros((b, n, h, 2), np.float32)
    sm = np.zeros((b, n), bool)
    for i in range(b):
        r = targets[i].shape[0]
        y[i, :, :r], tg[i, :r], sm[i, :r] = ys[i], targets[i], scoreds[i]
    out = {"y_hat": torch.from_numpy(y)[:, :, :, :h], "pi": torch.from_numpy(np.stack(pis))}
    return metric(out, torch.from_numpy(tg), torch.from_numpy(sm))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mirror", default=DEFAULT_MIRROR)
    ap.add_argument("--out", default=DEFAULT_OUT)
    args = ap.parse_args()
    commit = subprocess.run(["git", "-C", args.mirror, "rev-parse", "HEAD"], check=True,
                            capture_output=True, text=True).stdout.strip()
    os.makedirs(args.out, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="sharp_official_metrics_") as tmp:
        classes = load_official(args.mirror, tmp)
        scenes = build_scenes(np.random.default_rng(20260))

        seq = {name: cls() for name, cls in classes.items()}
        per_call = {name: [] for name in classes}
        meta_scenes = []
        for i, (sname, (y, pi, t, s)) in enumerate(scenes):
            rec = {"y_hat": y, "pi": pi, "target": t, "scored": s}
            for name in classes:
                v = call(seq[name], [y], [pi], [t], [s])
                per_call[name].append(v)
                rec[name] = np.float32(v.item())
            one = classes["actor_mr"]()
            call(one, [y], [pi], [t], [s])
            rec["actor_mr_missed"] = np.int64(round(one.sum.item()))
            rec["actor_mr_agents"] = np.int64(one.count.item())
            np.savez(os.path.join(args.out, f"scene_{i:02d}.npz"), **rec)
            meta_scenes.append({"name": sname, "rows": int(t.shape[0]), "horizon": int(t.shape[1]),
                                "scored": int(s.sum()), **{n: float(rec[n]) for n in classes},
                                "missed": int(rec["actor_mr_missed"])})
            print(f"scene_{i:02d} {sname:26s} R={t.shape[0]} H={t.shape[1]} "
                  + " ".join(f"{n}={float(rec[n]):.6f}" for n in classes))

        # The crafted cases must show what they were built for (else the goldens test nothing).
        by_name = {m["name"]: m for m in meta_scenes}
        assert by_name["tie_first_world_h60"]["missed"] == 2 and by_name["tie_reversed_h100"]["missed"] == 1
        assert by_name["miss_threshold_h60"]["missed"] == 2                  # 2.001 and 2.0001 m; not 2.0
        assert abs(by_name["large_logits_h100"]["avg_brier_min_fde"] - 1.25) < 0.05   # world 1, not world 0
        assert by_name["invalid_rows_h60"]["scored"] == 3 and by_name["eight_rows_padded_h100"]["scored"] == 7

        acc = {}
        for name in classes:
            acc[f"seq_{name}"] = np.float32(seq[name].compute().item())
            acc[f"seq_lightning_{name}"] = np.float64(np.mean([v.item() for v in per_call[name]]))

        # Padded batches of several scenes of one horizon, in scene order.
        by_h = {}
        for i, (_, (y, pi, t, s)) in enumerate(scenes):
            by_h.setdefault(t.shape[1], []).append(i)
        batches = []
        for h in sorted(by_h):
            idx = by_h[h]
            batches += [idx[j:j + 3] for j in range(0, len(idx), 3)]
        width = max(len(b) for b in batches)
        acc["batch_scenes"] = np.array([b + [-1] * (width - len(b)) for b in batches], np.int32)
        batched = {name: cls() for name, cls in classes.items()}
        for name in classes:
            vals = []
            for b in batches:
                vals.append(call(batched[name], *[[scenes[i][1][j] for i in b] for j in range(4)]).item())
            acc[f"batch_{name}"] = np.float32(vals)
            acc[f"batched_{name}"] = np.float32(batched[name].compute().item())
        np.savez(os.path.join(args.out, "accumulated.npz"), **acc)
        for k, v in acc.items():
            print(k, v)

    with open(os.path.join(args.out, "meta.json"), "w") as f:
        json.dump({"official_commit": commit, "generator": "codegen/tools/make_official_ma_metric_goldens.py",
                   "torch": torch.__version__, "num_worlds": K, "pred_steps": T_F, "scenes": meta_scenes,
                   "batches": [list(map(int, b)) for b in batches]}, f, indent=1)


if __name__ == "__main__":
    main()
