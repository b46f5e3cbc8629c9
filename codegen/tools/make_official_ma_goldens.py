#!/usr/bin/python3
"""Golden outputs of the OFFICIAL multi-agent SHARP code on a synthetic scene.

Not run in CI: it needs the bare mirror of github.com/a-pru/sharp. Usage:

    PYTHONPATH=codegen /usr/bin/python3 codegen/tools/make_official_ma_goldens.py \
        [--mirror CLONE_OF_a-pru/sharp] [--out tests/data/official_golden_ma]

What it does, for each golden (seed 4 with biased interaction, seed 11 without):
  1. exports the official `src/` and `conf/` (git archive HEAD) to a temporary
     directory outside this repository; nothing of it is copied into the repo.
     With torch < 2 one expression of the export is patched:
     `actor_type_embed[mask.int()+1]` -> `[mask.long()+1]` (torch 1.13 refuses
     int32 indices; the selected rows are the same);
  2. stubs what evaluation does not need: timm's DropPath (identity),
     pytorch_lightning (LightningModule = nn.Module, logging no-ops),
     torchmetrics (the metric objects are never evaluated here), the CUDA uuid
     print, and torch>=2's LRScheduler name (alias of _LRScheduler);
  3. in a temporary working directory writes
     exps/av2_single_agent/checkpoints/av2_sa.ckpt (the random SA checkpoint of
     the seed), which `Sharp(ma=True)` loads; builds the official
     `StreamLightningModule(model=Sharp(AV2 settings, dual=True, ma=True), ma=True)`
     and loads our random MA checkpoint into it with strict=True;
  4. runs the official `validation_step` (Sharp, getScenario, consistency module,
     memory overwrite: the official code path itself; its loss and metric calls
     are replaced by no-ops) over one scene of 4 rows and 8 steps
     (tests/python/parity_streams_ma.py, golden_rows: collate_fn layout,
     bs_indices all 0, one 2 s gap), with forward hooks on the consistency
     module and its blocks;
  5. writes tests/data/official_golden_ma/<name>/step_<i>.npz holding the inputs
     (in_<key>, every batch key) and outputs: row_y_hat (R,K,T_f,4), row_pi (R,K),
     row_x_mode (R,K,D: Sharp's x_mode before the overwrite), world_y_hat
     (K,R,T_f,2), world_pi (K,), world_x_mode (K,R,D), memory_glo_y_hat
     (R,K,T_f,2) after the overwrite (memory x_mode is world_x_mode transposed,
     checked here and not stored twice), and per block of
     the consistency module: cm_pos_embed (R,D), cm_tokens (R*K,D: the blocks1
     input), cm_blocks1_<j> (R*K,D), cm_blocks2_<j> (K,R,D); plus meta.json.
  6. the blocks1 quirk, at module level (crafted.npz): two crafted scenes (one
     with a padded row, one with a row whose single-agent endpoint is within
     1 m) run as one batch of B = 2 and each alone; the official outputs of
     both are stored and meta.json gives how much batching changes them.
"""
import argparse
import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import types

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "tests", "python"))

from sharp_codegen import random_checkpoint as rc  # noqa: E402
import parity_streams_ma as pm  # noqa: E402

GOLDENS = (("seed4_biased", 4, True), ("seed11_unbiased", 11, False))   # seeds whose streams stand both ways
# A local clone of the official repository (github.com/a-pru/sharp).
DEFAULT_MIRROR = os.environ.get("SHARP_OFFICIAL_REPO", "a-pru-sharp")
INT_INDEX = "self.actor_type_embed[mask.int()+1]"


def export_official(mirror: str, dest: str) -> dict:
    commit = subprocess.run(["git", "-C", mirror, "rev-parse", "HEAD"], check=True,
                            capture_output=True, text=True).stdout.strip()
    data = subprocess.run(["git", "-C", mirror, "archive", "HEAD", "src", "conf"], check=True,
                          capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(dest)
    patches = []
    if int(torch.__version__.split(".")[0]) < 2:
        path = os.path.join(dest, "src", "model", "ma_consistency_module.py")
        with open(path) as f:
            text = f.read()
        if text.count(INT_INDEX) != 1:
            raise RuntimeError("the official consistency module changed: check the int32 index patch")
        with open(path, "w") as f:
            f.write(text.replace(INT_INDEX, "self.actor_type_embed[mask.long()+1]"))
        patches.append("ma_consistency_module.py: actor_type_embed[mask.int()+1] -> [mask.long()+1] (torch < 2)")
    return {"commit": commit, "patches": patches}


def install_stubs():
    class DropPath(torch.nn.Module):
        def __init__(self, drop_prob=0.0):
            super().__init__()

        def forward(self, x):
            return x

    timm, models, layers = (types.ModuleType(n) for n in ("timm", "timm.models", "timm.models.layers"))
    layers.DropPath = DropPath
    timm.models, models.layers = models, layers

    pl = types.ModuleType("pytorch_lightning")

    class LightningModule(torch.nn.Module):
        def log(self, *a, **k):
            pass

        def log_dict(self, *a, **k):
            pass
    pl.LightningModule = LightningModule

    tm = types.ModuleType("torchmetrics")

    class Metric(torch.nn.Module):
        def __init__(self, *a, **k):
            super().__init__()

        def add_state(self, name, default, dist_reduce_fx=None):
            setattr(self, name, default)

    class MetricCollection(dict):
        def __call__(self, *a, **k):
            return {name: torch.tensor(0.0) for name in self}
    tm.Metric, tm.MetricCollection = Metric, MetricCollection
    sys.modules.update({"timm": timm, "timm.models": models, "timm.models.layers": layers,
                        "pytorch_lightning": pl, "torchmetrics": tm})
    import torch.optim.lr_scheduler as lrs
    if not hasattr(lrs, "LRScheduler"):
        lrs.LRScheduler = lrs._LRScheduler
    torch.cuda._raw_device_uuid_nvml = lambda: "no cuda (stub)"


def official_module(sharp, pl_modules, seed: int, biased: bool, workdir: str):
    """StreamLightningModule(ma=True) with the random MA weights, built in `workdir`."""
    ckpt_dir = os.path.join(workdir, "exps", "av2_single_agent", "checkpoints")
    os.makedirs(ckpt_dir, exist_ok=True)
    torch.save(rc.random_checkpoint(seed, biased), os.path.join(ckpt_dir, "av2_sa.ckpt"))
    cwd = os.getcwd()
    os.chdir(workdir)
    try:
        with contextlib.redirect_stdout(io.StringIO()):      # Sharp(ma=True) prints "grad <name>" per parameter
            model = sharp.Sharp(embed_dim=128, future_steps=100, encoder_depth=4, num_heads=8, mlp_ratio=4.0,
                                qkv_bias=False, drop_path=0.2, use_stream_encoder=True, use_stream_decoder=True,
                                use_target_context=True, dual=True, biased_interaction=biased, dm="av2", k=6,
                                ma=True)
            module = pl_modules.StreamLightningModule(model=model, ma=True)
    finally:
        os.chdir(cwd)
    module.load_state_dict(rc.random_ma_state_dict(seed, biased), strict=True)
    module.cal_loss = lambda out, data, tag="", ma=False: (torch.tensor(0.0), {f"{tag}reg_loss": torch.tensor(0.0)})
    return module.eval()


class Hooks:
    """Records the consistency module's inputs/outputs and per-block values at every call."""

    def __init__(self, cm):
        self.calls, self.cur = [], None
        self.handles = [cm.register_forward_pre_hook(self._pre), cm.register_forward_hook(self._post),
                        cm.pos_embed.register_forward_hook(self._save("cm_pos_embed")),
                        cm.blocks1[0].register_forward_pre_hook(lambda m, a: self._put("cm_tokens", a[0]))]
        for j, blk in enumerate(cm.blocks1):
            self.handles.append(blk.register_forward_hook(self._save(f"cm_blocks1_{j}")))
        for j, blk in enumerate(cm.blocks2):
            self.handles.append(blk.register_forward_hook(self._save(f"cm_blocks2_{j}")))

    def _put(self, key, value):
        self.cur[key] = value.detach().clone()

    def _save(self, key):
        return lambda m, a, out: self._put(key, out)

    def _pre(self, m, args):
        self.cur = {"input": {k: (v.detach().clone() if torch.is_tensor(v) else v) for k, v in args[0].items()}}

    def _post(self, m, args, out):
        self.cur["output"] = {k: v.detach().clone() for k, v in out.items()}
        self.calls.append(self.cur)

    def remove(self):
        for h in self.handles:
            h.remove()


def official_batch(batch, track_ids):
    data = {k: v.clone() for k, v in batch.items() if k != "bs_indices"}
    data["bs_indices"] = [int(b) for b in batch["bs_indices"]]    # a Python list, as collate_fn makes it
    data["track_id"] = [str(t) for t in track_ids]
    data["scenario_id"] = ["synthetic_ma"] * len(track_ids)
    return data


def run_golden(module, stream):
    hooks = Hooks(module.consitency_module)
    data = [official_batch(b, ids) for ids, b in stream]
    with torch.no_grad():
        outs = module.validation_step(data, 0)
    hooks.remove()
    if len(hooks.calls) != len(stream):
        raise RuntimeError("expected one consistency call per step")
    steps = []
    for (ids, batch), out, call in zip(stream, outs, hooks.calls):
        o, cm_out, mem = call["output"], call["output"], out["memory_dict"]
        rec = {"in_" + k: v for k, v in pm.scene_to_numpy(batch).items()}
        rec.update(row_y_hat=out["y_hat"], row_pi=out["pi"], row_x_mode=call["input"]["x_modes"][0],
                   world_y_hat=cm_out["y_hat"][0], world_pi=cm_out["pi"][0], world_x_mode=cm_out["x_mode"][0],
                   memory_glo_y_hat=mem["glo_y_hat"],
                   cm_pos_embed=call["cm_pos_embed"][0], cm_tokens=call["cm_tokens"])
        R, K = len(ids), 6
        if not torch.equal(mem["x_mode"], cm_out["x_mode"][0].transpose(0, 1)):   # stored once, as world_x_mode
            raise RuntimeError("memory x_mode is not the consistency x_mode")
        for j in range(3):
            rec[f"cm_blocks1_{j}"] = call[f"cm_blocks1_{j}"]
            rec[f"cm_blocks2_{j}"] = call[f"cm_blocks2_{j}"].view(1, K, R, -1)[0]
        steps.append({k: (v.numpy() if torch.is_tensor(v) else v) for k, v in rec.items()})
        del o
    return steps


def crafted_inputs():
    """Two scenes for the module-level goldens (same construction as the state-dict test's)."""
    g = torch.Generator().manual_seed(0)
    B, N, K, T, D = 2, 4, 6, 100, 128
    x_modes = 3.0 * torch.randn(B, N, K, D, generator=g)
    origins = torch.tensor([4821.0, -1936.0]) + 30.0 * torch.randn(B, N, 2, generator=g)
    thetas = 3.0 * torch.randn(B, N, generator=g)
    steps = torch.arange(1, T + 1, dtype=torch.float32)
    y = torch.zeros(B, N, K, T, 4)
    y[..., 0] = 0.5 * steps + torch.randn(B, N, K, T, generator=g)
    y[..., 1] = torch.randn(B, N, K, T, generator=g)
    y[0, 2, 3, -1, :2] = torch.tensor([0.3, -0.27])       # row 2 of scene 0 stands (SA endpoint)
    valid = torch.ones(B, N, dtype=torch.bool)
    valid[1, -1] = False                                   # scene 1 has 3 rows: its 4th is padding
    for t in (x_modes, origins, thetas, y):
        t[1, -1] = 0
    pis = torch.randn(B, N, K, generator=g)
    return {"x_modes": x_modes, "origins": origins, "thetas": thetas, "y_hats": y, "pis": pis,
            "x_key_valid_mask": valid}


def run_crafted(module):
    cm = module.consitency_module
    inp = crafted_inputs()
    rec = {"in_" + k: v for k, v in inp.items()}
    with torch.no_grad():
        both = cm(inp)
        alone = [cm({k: v[b:b + 1, :(4 if b == 0 else 3)] for k, v in inp.items()}) for b in range(2)]
    for key in ("y_hat", "pi", "x_mode"):
        rec["batched_" + key] = both[key]
    for b, out in enumerate(alone):
        for key in ("y_hat", "pi", "x_mode"):
            rec[f"alone{b}_{key}"] = out[key]
    quirk = {
        f"scene{b}": {
            "max_abs_y_hat_change_m": float((both["y_hat"][b:b + 1, :, :alone[b]["y_hat"].shape[2]]
                                             - alone[b]["y_hat"]).abs().max()),
            "max_abs_pi_change": float((both["pi"][b] - alone[b]["pi"][0]).abs().max()),
        } for b in range(2)}
    return {k: v.numpy() for k, v in rec.items()}, quirk


def main() -> int:
    ap = argparse.ArgumentParser(description="Write golden outputs of the official multi-agent SHARP code.")
    ap.add_argument("--mirror", default=DEFAULT_MIRROR)
    ap.add_argument("--out", default=os.path.join(REPO, "tests", "data", "official_golden_ma"))
    args = ap.parse_args()

    torch.set_num_threads(1)
    tmp = tempfile.mkdtemp(prefix="sharp_official_ma_")
    try:
        export = export_official(args.mirror, tmp)
        install_stubs()
        sys.path.insert(0, tmp)
        from src.model import pl_modules, sharp  # noqa: E402
        stream = pm.build_ma_stream(pm.golden_rows)
        for name, seed, biased in GOLDENS:
            module = official_module(sharp, pl_modules, seed, biased, os.path.join(tmp, "cwd_" + name))
            steps = run_golden(module, stream)
            folder = os.path.join(args.out, name)
            os.makedirs(folder, exist_ok=True)
            for i, rec in enumerate(steps):
                np.savez_compressed(os.path.join(folder, f"step_{i}.npz"), **rec)
            crafted, quirk = run_crafted(module)
            np.savez_compressed(os.path.join(folder, "crafted.npz"), **crafted)
            sd = rc.random_ma_state_dict(seed, biased)
            margin = pm.standing_margin([{"y_hat": torch.from_numpy(s["row_y_hat"]),
                                          "world": {"y_hat": torch.from_numpy(s["world_y_hat"])}} for s in steps])
            meta = {
                "name": name, "seed": seed, "biased_interaction": biased, "num_steps": len(steps),
                "rows": [ids for ids, _ in stream],
                "timestamps": [float(b["timestamp"][0]) for _, b in stream],
                "standing_rows": [[False] + [bool(v < 1.0) for v in
                                             np.linalg.norm(s["world_y_hat"][:, 1:, -1], axis=-1).min(0)]
                                  for s in steps],     # row 0 is never standing
                "standing_margin_m": margin,
                "weights_sha256": rc.state_dict_sha256(sd),
                "weights_sha256_definition": "random_checkpoint.state_dict_sha256 of random_ma_state_dict(seed, biased)",
                "random_checkpoint_generator_version": rc.GENERATOR_VERSION,
                "blocks1_batch_quirk": quirk,
                "torch_version": torch.__version__, "numpy_version": np.__version__,
                "official_repository": "github.com/a-pru/sharp", "official_commit": export["commit"],
                "patches_to_the_export": export["patches"],
                "produced_by": "PYTHONPATH=codegen /usr/bin/python3 codegen/tools/make_official_ma_goldens.py",
                "how": "official StreamLightningModule(ma=True).validation_step (Sharp dual=True ma=True, getScenario, "
                       "GlobalConsistencyModule, memory overwrite) on one scene per batch, random MA checkpoint loaded "
                       "strictly, eval + no_grad; loss/metrics stubbed; forward hooks on the consistency module",
            }
            with open(os.path.join(folder, "meta.json"), "w") as f:
                json.dump(meta, f, indent=1)
                f.write("\n")
            print(f"{name}: {folder}; standing margin {margin:.3g} m; blocks1 quirk {quirk}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
