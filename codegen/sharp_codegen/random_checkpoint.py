"""Random SHARP checkpoints in the official Lightning format, for tests.

Official initialisation leaves many tensors constant (LayerNorm 1/0, Linear
biases 0, MLN gamma/beta weights 0 which switches pose conditioning off,
BatchNorm statistics 0/1, id_bias_logit 0). A checkpoint with those values would
let an implementation that ignores them pass, so every tensor is drawn here,
scaled so that activations stay O(1..10), trajectories are metres and the mode
probabilities are not saturated:

  Linear/Conv weight   N(0, 1) * gain / sqrt(fan_in)    (gain < 1 on layers fed with metres)
  any bias             0.1 N(0, 1)                      (MLN gamma bias 1 + 0.1 N: near identity)
  LayerNorm / BN weight 1 + 0.1 N(0, 1), bias 0.1 N(0, 1)
  BN running_mean      0.1 N(0, 1), running_var U(0.5, 2), num_batches_tracked integer
  embeddings           N(0, 1) * 0.5; id_bias_logit N(0, 1)

Values come from one `np.random.default_rng(seed)` (PCG64, stable across numpy
versions and machines) drawn in the official state-dict order of the *biased*
model, in float64 and rounded to float32: the same seed gives bit-identical
weights everywhere, and the unbiased variant is the biased one minus the two
`id_bias_logit` keys.
"""
import hashlib
from collections import OrderedDict
from typing import Dict

import numpy as np
import torch
import torch.nn as nn

from .reference.config import AV2, SharpConfig
from .reference.model import SharpReference

GENERATOR_VERSION = 1

# Weight gains for layers whose inputs are metres (or many of them), so that
# pre-activations are O(1..10) rather than O(50).
_GAINS = {
    "pos_embed.0.weight": 0.1,
    "target_pos_embed.0.weight": 0.1,
    "target_center_embed.0.weight": 0.2,
    "traj_embed.0.weight": 0.2,
    "lane_embed.first_conv.0.weight": 0.2,
    "h_proj.weight": 0.5,
}


def _kinds(model: nn.Module) -> Dict[str, str]:
    """state-dict key -> kind, from the module that owns it."""
    kinds = {}
    for mod_name, mod in model.named_modules():
        prefix = mod_name + "." if mod_name else ""
        for name, _ in list(mod.named_parameters(recurse=False)) + list(mod.named_buffers(recurse=False)):
            key = prefix + name
            if isinstance(mod, (nn.LayerNorm, nn.BatchNorm1d)):
                kinds[key] = {"weight": "norm_weight", "bias": "bias"}.get(name, name)
            elif isinstance(mod, nn.Embedding) or name.endswith("type_embed"):
                kinds[key] = "embedding"
            elif name == "id_bias_logit":
                kinds[key] = "id_bias_logit"
            elif "bias" in name:
                kinds[key] = "bias"
            else:
                kinds[key] = "weight"
    return kinds


def _draw(rng: np.random.Generator, key: str, kind: str, shape) -> np.ndarray:
    if kind == "num_batches_tracked":
        return np.array(rng.integers(1000, 200000), dtype=np.int64)
    if kind == "running_var":
        return rng.uniform(0.5, 2.0, size=shape).astype(np.float32)
    n = rng.standard_normal(size=shape)
    if kind == "weight":
        fan_in = int(np.prod(shape[1:]))
        v = n * (_GAINS.get(key, 1.0) / np.sqrt(fan_in))
    elif kind == "norm_weight":
        v = 1.0 + 0.1 * n
    elif kind == "bias":
        v = (1.0 if key.endswith("mln.gamma.bias") else 0.0) + 0.1 * n
    elif kind == "running_mean":
        v = 0.1 * n
    elif kind == "embedding":
        v = 0.5 * n
    elif kind == "id_bias_logit":
        v = n
    else:
        raise ValueError(f"no rule for {key} ({kind})")
    return np.asarray(v).astype(np.float32)


def random_state_dict(seed: int, biased_interaction: bool = True, config: SharpConfig = AV2) -> "OrderedDict[str, torch.Tensor]":
    """Model state dict (keys without 'model.') in official order."""
    model = SharpReference(config.with_(biased_interaction=True))
    template = model.state_dict()
    kinds = _kinds(model)
    rng = np.random.default_rng(seed)
    out = OrderedDict()
    for key, t in template.items():
        arr = _draw(rng, key, kinds[key], tuple(t.shape))
        if not biased_interaction and key.endswith("id_bias_logit"):
            continue
        out[key] = torch.from_numpy(np.ascontiguousarray(arr)).reshape(t.shape)
    return out


def state_dict_sha256(state_dict) -> str:
    """sha256 of the tensors' bytes (little-endian, C order) concatenated in state-dict order."""
    h = hashlib.sha256()
    for v in state_dict.values():
        h.update(np.ascontiguousarray(v.numpy()).astype(v.numpy().dtype.newbyteorder("<")).tobytes())
    return h.hexdigest()


def hyper_parameters(seed: int, biased_interaction: bool, config: SharpConfig = AV2) -> dict:
    return {
        "model": {
            "_target_": "src.model.sharp.Sharp",
            "embed_dim": config.embed_dim, "future_steps": config.future_steps,
            "encoder_depth": config.encoder_depth, "num_heads": config.num_heads,
            "mlp_ratio": config.mlp_ratio, "qkv_bias": False, "drop_path": 0.2,
            "use_stream_encoder": True, "use_stream_decoder": True, "use_target_context": True,
            "dual": True, "biased_interaction": biased_interaction, "dm": "av2", "k": config.num_modes,
        },
        "random_checkpoint": {"seed": seed, "generator": "sharp_codegen.random_checkpoint",
                              "generator_version": GENERATOR_VERSION},
    }


def random_checkpoint(seed: int, biased_interaction: bool = True) -> dict:
    sd = random_state_dict(seed, biased_interaction)
    return {
        "state_dict": OrderedDict(("model." + k, v) for k, v in sd.items()),
        "epoch": 0,
        "global_step": 0,
        "pytorch-lightning_version": "2.4.0",
        "hyper_parameters": hyper_parameters(seed, biased_interaction),
    }


def write_random_checkpoint(path: str, seed: int, biased_interaction: bool = True) -> str:
    """Write the checkpoint; returns the sha256 of its weights (state_dict_sha256)."""
    ckpt = random_checkpoint(seed, biased_interaction)
    torch.save(ckpt, path)
    return state_dict_sha256(ckpt["state_dict"])
