"""The PyTorch reference reproduces the official SHARP implementation.

Goldens in tests/data/official_golden/<name>/ were produced by running the
official code (github.com/a-pru/sharp, commit in meta.json) with

    /usr/bin/python3 codegen/tools/make_official_goldens.py

which exports the official `src/` to a temporary directory (never into this
repo), stubs timm's DropPath, builds `Sharp(... dual=True, dm='av2', k=6)`,
loads our random checkpoint (seed in meta.json; biased_interaction on/off)
strictly, and runs it in eval mode under no_grad over a 3-step synthetic stream
(sharp_codegen.synthetic_stream, B = 2) passing memory_dict between steps. The
stored inputs are read here (not regenerated); the checkpoint is regenerated
from the seed and its sha256 must equal the one in meta.json.

Tolerances: max |diff| <= 1e-4 on y_hat (metres), y_hat_others and every float
memory tensor, <= 1e-5 on softmax(pi); masks, ids and integer tensors exact.
"""
import json
import os
import sys
import unittest

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import official_goldens as OG  # noqa: E402
from sharp_codegen import random_checkpoint as rc  # noqa: E402
from sharp_codegen import synthetic_stream as ss  # noqa: E402
from sharp_codegen.reference import AV2, MEMORY_KEYS, SharpReference  # noqa: E402

GOLDEN = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "official_golden")


def golden_dirs():
    return OG.golden_dirs(GOLDEN)


class OfficialGoldens(unittest.TestCase):
    def test_goldens_exist(self):
        names = [os.path.basename(d) for d in golden_dirs()]
        self.assertIn("seed1_biased", names)
        self.assertIn("seed2_unbiased", names)

    def test_reference_matches_official(self):
        for folder in golden_dirs():
            with self.subTest(golden=os.path.basename(folder)):
                self.check_golden(folder)

    def check_golden(self, folder):
        with open(os.path.join(folder, "meta.json")) as f:
            meta = json.load(f)
        sd = rc.random_state_dict(meta["seed"], meta["biased_interaction"])
        self.assertEqual(rc.state_dict_sha256(sd), meta["weights_sha256"],
                         "the random checkpoint generator drifted: regenerate the goldens "
                         "(codegen/tools/make_official_goldens.py) after checking why")
        model = SharpReference(AV2.with_(biased_interaction=meta["biased_interaction"]))
        model.load_state_dict(sd, strict=True)

        worst = {}
        for i, out, ref in OG.golden_steps(model, folder, meta["num_steps"], ss.batch_from_npz):
            memory = out["memory"]
            self.assertEqual(tuple(memory), MEMORY_KEYS)
            self.assertEqual(sorted("memory_" + k for k in memory),
                             sorted(k for k in ref if k.startswith("memory_")))
            OG.check_step(self, i, OG.reference_outputs(out, memory), ref, worst)

            inter = out["inter"]
            self.assertIs(inter["scene_encoded"], memory["x_encoder"])
            if i == 0:
                self.assertTrue(torch.equal(inter["y_hat_decoder"], out["y_hat"]))
            else:
                self.assertEqual(int(inter["relay_index"][0]), meta["relay_indices"][i - 1])
        print(f"\n  {meta['name']}: max |reference - official| over {meta['num_steps']} steps: "
              + ", ".join(f"{k} {v:.2e}" for k, v in worst.items() if v > 0 or not k.startswith("memory_")))


if __name__ == "__main__":
    unittest.main()
