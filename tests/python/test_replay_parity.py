"""End-to-end parity of the world-frame API with the official pipeline on the real AV2 scenario.

Run: SHARP_BUILD_DIR=build SHARP_TESTDATA=build/testdata PYTHONPATH=codegen \
     /usr/bin/python3 -m unittest discover -s tests/python -p test_replay_parity.py -v

C++ side: codegen/av2-import turns tests/data/av2/<id>/ into a scenario file and
$SHARP_BUILD_DIR/examples/sharp_replay replays it (prediction times 1..5 s, the
focal and the scored track, one stream each) with `--dump`, which writes the
world-frame outputs of WorldEngine::Step (float64 trajectories, float32
probabilities, float64 y_hat_others with their track ids).

Reference side: the official model inputs of those (time, target) cases, made by
the official Av2Extractor + Av2Dataset.process_single_agent + collate_fn
(tests/data/av2_preprocess_golden/goldens.npz, see its README), are fed as one
multi-step stream per target (memory chained from 1 s to 5 s) through the
PyTorch reference (codegen/sharp_codegen/reference) loaded from the same random
checkpoint ($SHARP_TESTDATA/rt_seed1.ckpt, the blob's source), and the focal-frame
outputs are rotated and translated to the world frame in float64 with the
golden origin and theta: X = ox + (cos * x - sin * y), Y = oy + (sin * x + cos * y);
y_hat_others first get each agent's own current position (x_centers) added,
as the official model predicts them relative to it (training target
`target - pos_ctr` in av2_dataset.py).

Every step of every target must agree within 1e-3 m (trajectories and
y_hat_others, per point) and 1e-4 (probabilities); the other agents must be the
same tracks in the same order. The maximum deviations are printed.
"""
import os
import shutil
import subprocess
import sys
import unittest

import numpy as np
import torch

from sharp_codegen.reference import load_reference_checkpoint

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from replay_fixtures import FOCAL, REPLAY, ROOT, SCORED, replay_workspace  # noqa: E402

GOLDENS = os.path.join(ROOT, "tests", "data", "av2_preprocess_golden", "goldens.npz")
TIMES = (1, 2, 3, 4, 5)                 # the goldens' split points (steps 10 .. 50)
TOL_M = 1e-3
TOL_PROB = 1e-4

AGENT_KEYS = ("x_positions_diff", "x_velocity_diff", "x_valid_mask", "x_key_valid_mask", "x_centers",
              "x_angles", "agent_ids")
LANE_KEYS = ("lane_positions", "lane_centers", "lane_angles", "lane_valid_mask", "lane_key_valid_mask",
             "lane_ids")


class Goldens:
    """Case-indexed view of goldens.npz (layout: tests/data/av2_preprocess_golden/README.md)."""

    def __init__(self, path):
        self.a = dict(np.load(path))
        n, m = self.a["num_agents"].astype(np.int64), self.a["num_lanes"].astype(np.int64)
        self.agent_off = np.concatenate([[0], np.cumsum(n)])
        self.lane_off = np.concatenate([[0], np.cumsum(m)])

    def case(self, step, target):
        hit = np.nonzero((self.a["step"] == step) & (self.a["target_id"] == target))[0]
        assert len(hit) == 1, (step, target)
        return int(hit[0])

    def batch(self, c):
        """The official batch of case c (B = 1), as the reference reads it."""
        a0, a1 = self.agent_off[c], self.agent_off[c + 1]
        l0, l1 = self.lane_off[c], self.lane_off[c + 1]
        b = {k: torch.from_numpy(self.a[k][a0:a1][None].copy()) for k in AGENT_KEYS}
        b.update({k: torch.from_numpy(self.a[k][l0:l1][None].copy()) for k in LANE_KEYS})
        attr = np.zeros((1, a1 - a0, 3), np.uint8)
        attr[0, :, 2] = self.a["x_type"][a0:a1]          # x_attr[..., 2]: the combined type the model reads
        b["x_attr"] = torch.from_numpy(attr)
        b["origin"] = torch.from_numpy(self.a["origin"][c:c + 1].copy())
        b["theta"] = torch.from_numpy(self.a["theta"][c:c + 1].copy())
        b["timestamp"] = torch.from_numpy(self.a["timestamp"][c:c + 1].copy())
        return b


def to_world(xy, origin, theta, base=None):
    """Focal frame (float32) -> world frame, float64; `base`: the point xy is relative to (focal frame)."""
    xy = np.asarray(xy, np.float64)
    if base is not None:
        xy = np.asarray(base, np.float64) + xy
    c, s = np.cos(np.float64(theta)), np.sin(np.float64(theta))
    out = np.empty_like(xy)
    out[..., 0] = np.float64(origin[0]) + (c * xy[..., 0] - s * xy[..., 1])
    out[..., 1] = np.float64(origin[1]) + (s * xy[..., 0] + c * xy[..., 1])
    return out


def softmax(x):
    x = np.asarray(x, np.float64)
    e = np.exp(x - x.max())
    return e / e.sum()


@unittest.skipUnless(os.path.exists(REPLAY), f"{REPLAY} not built")
class ReplayParity(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        torch.set_num_threads(1)
        cls.tmp, cls.ckpt, cls.blob, cls.scenario = replay_workspace("sharp_replay_parity_")
        cls.dump = os.path.join(cls.tmp, "dump")
        r = subprocess.run([REPLAY, cls.scenario, "--weights", cls.blob, "--dump", cls.dump,
                            "--last-time", str(TIMES[-1])], capture_output=True, text=True, timeout=300)
        cls.replay_stdout = r.stdout
        if r.returncode != 0:
            raise AssertionError(f"sharp_replay failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
        cls.goldens = Goldens(GOLDENS)
        cls.model = load_reference_checkpoint(cls.ckpt)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def cpp(self, t, target):
        d = os.path.join(self.dump, f"step_{t:02d}")
        with open(os.path.join(d, "status.txt")) as f:
            status = dict(line.split() for line in f)
        self.assertEqual(status.get(str(target)), "kOk", f"t={t} target {target}: {status}")
        load = lambda name: np.load(os.path.join(d, f"{target}_{name}.npy"))  # noqa: E731
        return {k: load(k) for k in ("trajectories", "probabilities", "frame", "others", "other_ids")}

    def test_world_frame_outputs_equal_the_reference_pipeline(self):
        worst = {"traj": 0.0, "others": 0.0, "prob": 0.0, "frame": 0.0}
        failures = []
        for target in (FOCAL, SCORED):
            memory = None
            for t in TIMES:
                c = self.goldens.case(10 * t, target)
                batch = self.goldens.batch(c)
                with torch.no_grad():
                    out = self.model(batch, memory)
                memory = out["memory"]
                origin, theta = self.goldens.a["origin"][c], self.goldens.a["theta"][c]
                ref_traj = to_world(out["y_hat"][0, ..., :2].numpy(), origin, theta)
                ref_prob = softmax(out["pi"][0].numpy())
                # y_hat_others: relative to each agent's own current position (the official training
                # target is future - pos_ctr), so the base is that agent's x_centers row.
                ref_others = to_world(out["y_hat_others"][0].numpy(), origin, theta,
                                      batch["x_centers"][0, 1:, None, :].numpy())
                ref_ids = batch["agent_ids"][0, 1:].numpy()

                got = self.cpp(t, target)
                self.assertEqual(got["trajectories"].shape, ref_traj.shape)
                np.testing.assert_array_equal(got["other_ids"], ref_ids, f"t={t} target {target}: other agents")
                d_frame = float(np.abs(got["frame"] - np.array([origin[0], origin[1], theta], np.float64)).max())
                d_traj = float(np.abs(got["trajectories"] - ref_traj).max())
                d_prob = float(np.abs(got["probabilities"].astype(np.float64) - ref_prob).max())
                d_others = float(np.abs(got["others"] - ref_others).max()) if len(ref_ids) else 0.0
                for k, v in (("traj", d_traj), ("others", d_others), ("prob", d_prob), ("frame", d_frame)):
                    worst[k] = max(worst[k], v)
                line = (f"  t={t} s target {target}: max |d trajectory| {d_traj:.2e} m, |d y_hat_others| "
                        f"{d_others:.2e} m ({len(ref_ids)} agents), |d probability| {d_prob:.2e}, "
                        f"|d frame| {d_frame:.1e}")
                print(line)
                if not (d_traj <= TOL_M and d_others <= TOL_M and d_prob <= TOL_PROB and d_frame == 0.0):
                    failures.append(line.strip())
        print(f"  worst over {2 * len(TIMES)} (time, target) steps: trajectories {worst['traj']:.2e} m, "
              f"y_hat_others {worst['others']:.2e} m, probabilities {worst['prob']:.2e}")
        self.assertFalse(failures, "tolerances exceeded (1e-3 m, 1e-4):\n" + "\n".join(failures))

    def test_replay_reports_the_first_step_as_new_and_the_rest_as_continued(self):
        lines = [l for l in self.replay_stdout.splitlines() if l.strip().startswith(("focal", "scored"))]
        self.assertEqual(len(lines), 2 * len(TIMES), self.replay_stdout)
        for i, l in enumerate(lines):
            self.assertIn("kOk", l)
            self.assertIn("new" if i < 2 else "cont", l, l)


if __name__ == "__main__":
    unittest.main()
