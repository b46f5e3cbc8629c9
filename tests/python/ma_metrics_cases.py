"""Test cases and expected values for the C++ multi-agent metrics (tests/cpp/test_ma_metrics.cpp).

An independent NumPy (float64) implementation of the official formulas of src/metrics/
(avg_min_ade.py, avg_min_fde.py, actor_mr.py, avg_brier_min_fde.py) for ONE scene, written from
their definitions (see core/sharp/metrics/ma_metrics.h), and the cases the C++ test builds with the
same integer generator (Lcg below; its values are exact binary fractions, so both sides see the same
inputs). Run

    PYTHONPATH=codegen /usr/bin/python3 tests/python/ma_metrics_cases.py

to print the expected-value table pasted into test_ma_metrics.cpp; tests/python/test_ma_metrics_cases.py
checks that the table there still equals what this file computes, and that this implementation
agrees with a float32 torch evaluation of the official formulas.
"""
import numpy as np

MISS_THRESHOLD = 2.0


class Lcg:
    """64-bit LCG (Knuth's MMIX constants); value() in [-2000, 2000] / scale."""

    def __init__(self, seed):
        self.x = seed & 0xFFFFFFFFFFFFFFFF

    def next(self):
        self.x = (self.x * 6364136223846793005 + 1442695040888963407) & 0xFFFFFFFFFFFFFFFF
        return self.x

    def value(self, scale):
        return float(((self.next() >> 33) % 4001) - 2000) / scale


def make_case(seed, K, R, T, H, valid=None):
    """y_hat [K,R,T,2], pi [K] (float32 values), target [R,H,2], row_valid [R] (uint8)."""
    g = Lcg(seed)
    target = np.array([[[g.value(16.0), g.value(16.0)] for _ in range(H)] for _ in range(R)])
    y_hat = np.zeros((K, R, T, 2))
    for k in range(K):
        for r in range(R):
            for t in range(T):
                base = target[r, min(t, H - 1)]
                y_hat[k, r, t, 0] = base[0] + g.value(768.0)
                y_hat[k, r, t, 1] = base[1] + g.value(768.0)
    pi = np.array([g.value(1024.0) for _ in range(K)], dtype=np.float32)
    row_valid = np.ones(R, dtype=np.uint8) if valid is None else np.array(valid, dtype=np.uint8)
    return y_hat, pi, target, row_valid


def cases():
    """name -> (y_hat, pi, target, row_valid, horizon). Mirrors MakeCase* in test_ma_metrics.cpp."""
    out = {}
    # 1. plain: 6 worlds, 3 rows, 5 predicted points, horizon 4 (point 4 ignored).
    out["plain"] = make_case(1, 6, 3, 5, 4) + (4,)
    # 2. a masked row (row 2) and the horizon equal to the prediction length.
    out["masked_row"] = make_case(2, 6, 4, 6, 6, valid=[1, 1, 0, 1]) + (6,)
    # 3. ties: worlds 1 and 4 identical and best; logits equal too.
    y, p, t, v = make_case(3, 6, 3, 4, 4)
    y[1] = t + 0.25  # every point off by (0.25, 0.25): the best world
    y[4] = y[1]
    p[4] = p[1]
    out["tie"] = (y, p, t, v, 4)
    # 4. Brier picks another world than minFDE: world 2 best FDE but tiny probability,
    #    world 5 slightly worse FDE and probability ~1.
    y, p, t, v = make_case(4, 6, 2, 3, 3)
    y[2] = t + 0.5
    y[5] = t + 0.75
    p[:] = np.float32(-4.0)
    p[5] = np.float32(6.0)
    out["brier"] = (y, p, t, v, 3)
    # 5. miss threshold: row 0 misses by exactly 2 m (not missed), row 1 by 2 m + 2^-40 (missed),
    #    in world 0, which is made best; 1 point.
    y, p, t, v = make_case(5, 6, 2, 1, 1)
    for k in range(1, 6):
        y[k] = t + 10.0
    y[0, 0, 0] = t[0, 0] + np.array([2.0, 0.0])
    y[0, 1, 0] = t[1, 0] + np.array([0.0, 2.0 + 2.0 ** -40])
    out["threshold"] = (y, p, t, v, 1)
    # 6. a target that ends early: its missing steps are (0, 0) in the row frame (official quirk).
    y, p, t, v = make_case(6, 6, 3, 8, 8)
    t[1, 5:] = 0.0
    out["missing_future"] = (y, p, t, v, 8)
    return out


def scene_metrics(y_hat, pi, target, row_valid, horizon):
    """The official per-scene values, float64 (softmax in float64 as the official)."""
    h = horizon
    yh = np.asarray(y_hat, dtype=np.float64)[:, :, :h]
    tg = np.asarray(target, dtype=np.float64)[:, :h]
    valid = np.asarray(row_valid).astype(bool)
    n = valid.sum()
    dist = np.sqrt(((yh - tg[None]) ** 2).sum(-1))  # [K, R, H]
    ade = dist.mean(-1)
    fde = dist[..., -1]
    avg_ade = (ade * valid).sum(-1) / n
    avg_fde = (fde * valid).sum(-1) / n
    logits = np.asarray(pi, dtype=np.float64)
    e = np.exp(logits - logits.max())
    prob = e / e.sum()
    best = int(np.argmin(avg_fde))  # first minimum
    missed = int(((fde[best] > MISS_THRESHOLD) & valid).sum())
    return {
        "avg_min_ade": float(avg_ade.min()),
        "avg_min_fde": float(avg_fde.min()),
        "avg_brier_min_fde": float((avg_fde + (1.0 - prob) ** 2).min()),
        "best_world": best,
        "missed": missed,
        "num_agents": int(n),
        "actor_mr": missed / float(n),
    }


FIELDS = ["avg_min_ade", "avg_min_fde", "avg_brier_min_fde", "best_world", "missed", "num_agents", "actor_mr"]


def table():
    """The C++ table lines: {"name", ade, fde, brier, best, missed, agents, mr},"""
    lines = []
    for name, c in cases().items():
        m = scene_metrics(*c)
        lines.append('    {"%s", %.17g, %.17g, %.17g, %d, %d, %d, %.17g},' % (
            name, m["avg_min_ade"], m["avg_min_fde"], m["avg_brier_min_fde"], m["best_world"], m["missed"],
            m["num_agents"], m["actor_mr"]))
    return lines


if __name__ == "__main__":
    print("\n".join(table()))
