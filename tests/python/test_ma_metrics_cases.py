"""The expected multi-agent metric values in tests/cpp/test_ma_metrics.cpp are what
tests/python/ma_metrics_cases.py computes, and that NumPy implementation agrees with the official
formulas evaluated as the official code does (torch, float32, batch of one scene)."""
import os
import re
import sys
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ma_metrics_cases as mc  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CPP_TEST = os.path.join(ROOT, "tests", "cpp", "test_ma_metrics.cpp")


def official_float32(y_hat, pi, target, row_valid, horizon):
    """src/metrics/{avg_min_ade,avg_min_fde,actor_mr,avg_brier_min_fde}.py for B = 1, in torch
    float32 as the official code runs them (shapes y_hat [1,K,N,T,2], target [1,N,T,2])."""
    import torch
    y = torch.tensor(y_hat, dtype=torch.float32)[None, :, :, :horizon]
    t = torch.tensor(target, dtype=torch.float32)[None]
    mask = torch.tensor(row_valid.astype(bool))[None]
    p = torch.tensor(pi, dtype=torch.float32)[None]
    w = mask.unsqueeze(1).float()
    n = w.sum(-1)
    dist = torch.norm(y - t.unsqueeze(1), dim=-1)  # [1, K, N, T]
    avg_ade = (dist.mean(-1) * w).sum(-1) / n
    fde = dist[..., -1]
    avg_fde = (fde * w).sum(-1) / n
    best = torch.argmin(avg_fde, dim=-1)
    missed = fde[torch.arange(1), best] > mc.MISS_THRESHOLD
    missed[~mask] = False
    brier = avg_fde.clone()
    brier += (1 - torch.softmax(p.double(), dim=-1)) ** 2
    return {
        "avg_min_ade": float(avg_ade.min(-1)[0]),
        "avg_min_fde": float(avg_fde.min(-1)[0]),
        "avg_brier_min_fde": float(brier.min(-1)[0]),
        "best_world": int(best),
        "missed": int(missed.sum()),
        "num_agents": int(mask.sum()),
    }


class MaMetricsCases(unittest.TestCase):
    def test_cpp_table_equals_script(self):
        with open(CPP_TEST) as f:
            text = f.read()
        rows = re.findall(r'^    \{"[a-z_]+",.*\},$', text, flags=re.M)
        self.assertEqual(rows, mc.table())

    def test_numpy_matches_official_float32_evaluation(self):
        checked = 0
        for name, case in mc.cases().items():
            if name == "threshold":
                continue  # 2 m + 2^-40 is not a float32: float64 only tells '>' from '>='
            with self.subTest(case=name):
                want = mc.scene_metrics(*case)
                got = official_float32(*case)
                for key in ("avg_min_ade", "avg_min_fde", "avg_brier_min_fde"):
                    self.assertAlmostEqual(got[key], want[key], delta=2e-6 * max(1.0, abs(want[key])))
                for key in ("best_world", "missed", "num_agents"):
                    self.assertEqual(got[key], want[key])
                checked += 1
        self.assertEqual(checked, 5)

    def test_cases_exercise_what_they_claim(self):
        c = mc.cases()
        tie = mc.scene_metrics(*c["tie"])
        self.assertEqual(tie["best_world"], 1)
        y = c["tie"][0]
        self.assertTrue(np.array_equal(y[1], y[4]))
        brier = c["brier"]
        m = mc.scene_metrics(*brier)
        self.assertEqual(m["best_world"], 2)
        self.assertGreater(m["avg_brier_min_fde"], m["avg_min_fde"] + 0.2)  # world 5 won the Brier minimum
        self.assertEqual(mc.scene_metrics(*c["threshold"])["missed"], 1)
        self.assertTrue((c["missing_future"][2][1, 5:] == 0).all())


if __name__ == "__main__":
    unittest.main()
