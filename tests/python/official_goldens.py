"""Our PyTorch reference against the official code's golden outputs, shared by
test_reference_golden.py (AV2, tests/data/official_golden) and
test_preset_parity.py (AV1, nuScenes, custom; tests/data/official_golden_presets):
the golden folders, the tolerances, the step loop and the per-step comparison."""
import glob
import os

import numpy as np
import torch

# max |reference - official|: metres for y_hat / y_hat_others; every float memory tensor MEMORY_TOL.
TOL = {"y_hat": 1e-4, "y_hat_others": 1e-4, "softmax_pi": 1e-5, "pi": 1e-4}
MEMORY_TOL = 1e-4


def golden_dirs(root):
    """The golden folders under root (those with a meta.json), sorted."""
    return sorted(d for d in glob.glob(os.path.join(root, "*")) if os.path.isfile(os.path.join(d, "meta.json")))


def golden_steps(model, folder, num_steps, load_inputs):
    """Our reference over the steps of a golden folder, memory passed from step to step (no_grad,
    with intermediates): (step, reference output, golden outputs of that step) per step."""
    memory = None
    for i in range(num_steps):
        batch = load_inputs(os.path.join(folder, f"step_{i}_inputs.npz"))
        with np.load(os.path.join(folder, f"step_{i}_outputs.npz")) as z:
            ref = {k: z[k] for k in z.files}
        with torch.no_grad():
            out = model(batch, memory, intermediates=True)
        memory = out["memory"]
        yield i, out, ref


def reference_outputs(out, memory):
    """A reference step's outputs under the keys of the goldens' step_<i>_outputs.npz."""
    mine = {"y_hat": out["y_hat"], "pi": out["pi"], "softmax_pi": torch.softmax(out["pi"], dim=-1),
            "y_hat_others": out["y_hat_others"]}
    mine.update({"memory_" + k: v for k, v in memory.items()})
    return mine


def check_step(test, step, mine, ref, worst, check_dtype=True):
    """Every golden tensor of one step: same shape (and dtype where check_dtype), integers and masks
    exact, floats within TOL / MEMORY_TOL; worst[key] keeps the largest deviation seen."""
    for key, expected in ref.items():
        got = mine[key].numpy()
        test.assertEqual(got.shape, expected.shape, f"step {step} {key} shape")
        if check_dtype:
            test.assertEqual(got.dtype, expected.dtype, f"step {step} {key} dtype")
        if expected.dtype.kind in "biu":
            test.assertTrue(np.array_equal(got, expected), f"step {step} {key} differs")
            continue
        dev = float(np.abs(got.astype(np.float64) - expected.astype(np.float64)).max())
        worst[key] = max(worst.get(key, 0.0), dev)
        test.assertLessEqual(dev, TOL.get(key, MEMORY_TOL), f"step {step} {key}: max |diff| {dev:.3g}")
