"""The MA parity stream (tests/python/parity_streams_ma.py) has what the MA parity
test relies on, and the reference's row handling is what the engine decisions say.

Stream: >= 6 steps of one scene with 3-8 rows, a standing row agent, a row agent
entering late (no memory at its first step), context agents entering and
leaving, a 2 s gap; every standing decision >= 5 mm from its threshold; the
written directories follow the documented format.
Reference: a batched R-row step equals the rows run one by one (unpadded); a
row without memory runs as the single-agent first step of that row (with
new_mode_embed) while the other rows stream; the memory overwrite is the
world-oriented consistency y_hat and the consistency x_mode of each row.
"""
import json
import os
import sys
import tempfile
import unittest

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import parity_streams_ma as pm  # noqa: E402
from sharp_codegen import random_checkpoint as rc  # noqa: E402
from sharp_codegen.reference.geometry import world_oriented  # noqa: E402
from sharp_codegen.reference.multi_agent import load_ma_checkpoint, ma_step, split_rows  # noqa: E402


def dev(a, b):
    return float((a.double() - b.double()).abs().max())


class MaStreams(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        torch.set_num_threads(1)
        cls.ma = load_ma_checkpoint(rc.random_ma_checkpoint(4))
        cls.world = pm.ma_world()
        cls.stream = pm.build_ma_stream(pm.parity_rows, cls.world)
        cls.outs = pm.run_reference(cls.ma, cls.stream)

    def test_stream_properties(self):
        self.assertGreaterEqual(len(self.stream), 6)
        rows = [ids for ids, _ in self.stream]
        self.assertTrue(all(3 <= len(r) <= 8 for r in rows))
        self.assertNotIn(pm.LATE, rows[pm.LATE_FROM_STEP - 1])
        self.assertIn(pm.LATE, rows[pm.LATE_FROM_STEP])
        ts = [float(b["timestamp"][0]) for _, b in self.stream]
        self.assertIn(2.0, np.round(np.diff(ts), 4).tolist())
        for ids, b in self.stream:
            self.assertEqual(b["agent_ids"][:, 0].tolist(), ids)          # row agent first in its row
            self.assertTrue(bool(b["x_key_valid_mask"][:, 0].all()))
            self.assertTrue(bool((b["bs_indices"] == 0).all()))
        # standing agent: same world position at every step; moving ones move
        s = rows[0].index(pm.STANDING)
        origins = torch.stack([b["origin"][s] for _, b in self.stream])
        self.assertEqual(dev(origins, origins[:1].expand_as(origins)), 0.0)
        # context agents of the reference row enter and leave
        sets = [set(b["agent_ids"][0][b["x_key_valid_mask"][0]].tolist()) - set(ids) for ids, b in self.stream]
        self.assertTrue(any(a - b for a, b in zip(sets[1:], sets[:-1])), "no context agent enters")
        self.assertTrue(any(b - a for a, b in zip(sets[1:], sets[:-1])), "no context agent leaves")
        # padding inside the scene
        self.assertTrue(any(len(set(b["x_key_valid_mask"].sum(1).tolist())) > 1 for _, b in self.stream))
        self.assertGreater(pm.standing_margin(self.outs), 5e-3)
        table = [v for r in pm.standing_table(self.outs) for v in r[1:]]
        self.assertTrue(any(v < 1 for v in table) and any(v > 1 for v in table))

    def test_written_format(self):
        with tempfile.TemporaryDirectory() as tmp:
            meta = pm.write_parity_stream(tmp, self.ma, self.stream)
            with open(os.path.join(tmp, "rows.json")) as f:
                self.assertEqual(json.load(f), json.loads(json.dumps(meta)))
            self.assertEqual(meta["format"], "sharp-ma-parity-1")
            self.assertEqual(meta["num_streams"], 5)
            late = meta["steps"][pm.LATE_FROM_STEP]["rows"][-1]
            self.assertEqual((late["track_id"], late["new"]), (pm.LATE, True))
            self.assertTrue(all(r["new"] for r in meta["steps"][0]["rows"]))
            self.assertFalse(any(r["new"] for r in meta["steps"][1]["rows"]))
            self.assertEqual(meta["steps"][-1]["dropped"], [3])          # the walker's stream
            for i, ((ids, batch), out) in enumerate(zip(self.stream, self.outs)):
                step = meta["steps"][i]
                R = len(ids)
                for key, dt in pm.MA_BATCH_DTYPES.items():
                    arr = np.load(os.path.join(tmp, step["dir"], key + ".npy"))
                    self.assertEqual(arr.dtype, dt, key)
                    self.assertEqual(arr.shape[0], R, key)
                shapes = {"y_hat": (R, 6, 100, 4), "pi": (R, 6), "world_y_hat": (6, R, 100, 2), "world_pi": (6,),
                          "world_x_mode": (6, R, 128)}
                for key, shape in shapes.items():
                    arr = np.load(os.path.join(tmp, step["ref"], key + ".npy"))
                    self.assertEqual((arr.shape, arr.dtype), (shape, np.float32), key)
                np.testing.assert_array_equal(np.load(os.path.join(tmp, step["ref"], "world_pi.npy")),
                                              out["world"]["pi"].numpy())

    def test_batched_rows_equal_rows_one_by_one(self):
        ids, batch = self.stream[3]
        memories_prev = pm.run_reference(self.ma, self.stream[:3])[-1]["memories"]
        with torch.no_grad():
            batched = ma_step(self.ma, batch, memories_prev)
            # unpadded rows: each row preprocessed alone
            rows = [pm.scene_batch(self.world, [t], self.world.step_frames()[3]) for t in ids]
            for r in rows:
                del r["bs_indices"]
            one_by_one = ma_step(self.ma, rows, memories_prev, intermediates=True)    # row-by-row path
        self.assertLess(dev(batched["world"]["y_hat"], one_by_one["world"]["y_hat"]), 1e-3)
        self.assertLess(dev(batched["world"]["pi"], one_by_one["world"]["pi"]), 1e-4)
        self.assertLess(dev(batched["y_hat"], one_by_one["y_hat"]), 1e-3)

    def test_late_row_is_a_first_step_and_memory_is_overwritten(self):
        i = pm.LATE_FROM_STEP
        ids, batch = self.stream[i]
        out = self.outs[i]
        r = ids.index(pm.LATE)
        row = split_rows(batch)[r]
        with torch.no_grad():
            alone = self.ma.model(row, None, new_modes=torch.tensor([True]))
            streamed = self.ma.model(row, self.outs[i - 1]["memories"][0], new_modes=torch.tensor([True]))
        self.assertLess(dev(out["y_hat"][r:r + 1], alone["y_hat"]), 1e-4)
        self.assertGreater(dev(out["y_hat"][r:r + 1], streamed["y_hat"]), 1e-2)   # the memory would matter
        for q, mem in enumerate(out["memories"]):
            expect = world_oriented(out["world"]["y_hat"][:, q].unsqueeze(0), mem["rot_mat"])
            self.assertTrue(torch.equal(mem["glo_y_hat"], expect))
            self.assertTrue(torch.equal(mem["x_mode"][0], out["world"]["x_mode"][:, q]))
            self.assertTrue(torch.equal(mem["x_encoder"], out["rows"][q]["memory"]["x_encoder"]))


if __name__ == "__main__":
    unittest.main()
