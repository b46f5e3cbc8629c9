"""Random SHARP checkpoints in the official Lightning format, for tests.

Official initialisation leaves many tensors constant (LayerNorm 1/0, Linear
biases 0, MLN gamma/beta weights 0 which switches pose conditioning off,
BatchNorm statistics 0/1, id_bias_logit 0). A checkpoint with those values would
let an implementation that ignores them pass, so every tensor is drawn here,
scaled so that activations stay O(1..10), trajectories are metres and the mode
probabilities are not saturated (z = unit-variance noise, see below):

  Linear/Conv weight    z * gain / sqrt(fan_in)    (gain < 1 on layers fed with metres, > 1 on the heads)
  any bias              0.1 z                      (MLN gamma bias 1 + 0.1 z: near identity;
                                                    decoder.loc.2.bias adds a 5.5 m/s drive along +x)
  LayerNorm / BN weight 1 + 0.1 z, bias 0.1 z
  BN running_mean       0.1 z, running_var uniform in [0.5, 2), num_batches_tracked an integer
  embeddings            0.5 z; id_bias_logit z

Multi-agent checkpoints (`random_ma_checkpoint`) hold the same `model.*` tensors
as the single-agent checkpoint of the same seed (drawn first, identically), then
`model.decoder.new_mode_embed.weight` (0.5 z) and every `consitency_module.*`
tensor by the same rules, in the official order. Consistency-module specials:
pos_embed.0 gain 0.1 (metres in), loc.4 gain 3 (worlds spread by about a metre), pi.4
gain 4 (world probabilities not uniform), and loc.4.bias drives along +x like
decoder.loc.2.bias at every step but the last, which stays near the row's
origin so that the module's own standing test (endpoint within 1 m) goes both
ways; next-step context (endpoint index 59) still sees a moving target.

Bit-identical everywhere: the values come from the raw 64-bit stream of
`np.random.default_rng(seed)`'s PCG64 bit generator (stable across numpy
versions and machines, unlike the Generator's distribution algorithms), turned
into uniforms exactly and into z = (u1 + u2 + u3 + u4 - 2) * sqrt(3)
(Irwin-Hall, mean 0, variance 1) with plain IEEE float64 arithmetic, drawn in the
official state-dict order of the *biased* model and rounded to float32 once. The
unbiased variant is the biased one minus the two `id_bias_logit` keys.
"""
import hashlib
from collections import OrderedDict
from typing import Dict

import numpy as np
import torch
import torch.nn as nn

from .reference.config import AV2, SharpConfig
from .reference.consistency import ConsistencyModule
from .reference.model import SharpReference

GENERATOR_VERSION = 2

MODEL_PREFIX = "model."
CONSISTENCY_PREFIX = "consitency_module."   # official spelling
NEW_MODE_KEY = "decoder.new_mode_embed.weight"

# Weight gains: below 1 for layers whose inputs are metres (or many of them), so
# that pre-activations are O(1..10) rather than O(50); above 1 for the heads.
_GAINS = {
    "pos_embed.0.weight": 0.1,
    "target_pos_embed.0.weight": 0.1,
    "target_center_embed.0.weight": 0.2,
    "traj_embed.0.weight": 0.2,
    "lane_embed.first_conv.0.weight": 0.2,
    "h_proj.weight": 0.5,
    # output heads: modes spread by several metres, so that their target-centric sets differ
    "decoder.loc.2.weight": 4.0,
    "stream_loc.4.weight": 2.0,
    "dense_predictor.2.weight": 4.0,
    # consistency module (prefixed: its names overlap the model's)
    CONSISTENCY_PREFIX + "pos_embed.0.weight": 0.1,
    CONSISTENCY_PREFIX + "loc.4.weight": 3.0,
    CONSISTENCY_PREFIX + "pi.4.weight": 4.0,
}


def _forward_motion(steps: int, metres_per_step: float = 0.55) -> np.ndarray:
    """Flattened [x0, y0, x1, y1, ...] of a drive along +x: the decoder's mean trajectory.

    Makes the endpoint (index 59) of every mode lie ~25-35 m ahead, so that the
    target-centric sets differ per mode and the focal agent itself is sometimes
    farther than 30 m from it (the "token 0 is always in the set" rule matters).
    A bias does not amplify rounding, so the comparison tolerances are not eaten.
    """
    out = np.zeros((steps, 2))
    out[:, 0] = metres_per_step * np.arange(1, steps + 1)
    return out.reshape(-1)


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


def _uniform(rng: np.random.Generator, shape) -> np.ndarray:
    """Uniform in [0, 1) with 53 random bits, exactly, from the raw PCG64 stream."""
    raw = rng.bit_generator.random_raw(int(np.prod(shape, dtype=np.int64)))
    return ((raw >> np.uint64(11)).astype(np.float64) * 2.0 ** -53).reshape(shape)


def _noise(rng: np.random.Generator, shape) -> np.ndarray:
    """Unit-variance noise z = (u1 + u2 + u3 + u4 - 2) * sqrt(3), summed left to right."""
    u = _uniform(rng, (4,) + tuple(shape))
    return (((u[0] + u[1]) + u[2]) + u[3] - 2.0) * np.sqrt(3.0)


def _draw(rng: np.random.Generator, key: str, kind: str, shape) -> np.ndarray:
    if kind == "num_batches_tracked":
        return np.array(1000 + int(rng.bit_generator.random_raw() % np.uint64(199000)), dtype=np.int64)
    if kind == "running_var":
        return (0.5 + 1.5 * _uniform(rng, shape)).astype(np.float32)
    n = _noise(rng, shape)
    if kind == "weight":
        fan_in = int(np.prod(shape[1:]))
        v = n * (_GAINS.get(key, 1.0) / np.sqrt(fan_in))
    elif kind == "norm_weight":
        v = 1.0 + 0.1 * n
    elif kind == "bias":
        v = (1.0 if key.endswith("mln.gamma.bias") else 0.0) + 0.1 * n
        if key == "decoder.loc.2.bias":
            v = v + _forward_motion(shape[0] // 2)
        elif key == CONSISTENCY_PREFIX + "loc.4.bias":
            drive = _forward_motion(shape[0] // 2)
            drive[-2:] = 0.0          # last point near the origin: the standing test goes both ways
            v = v + drive
    elif kind == "running_mean":
        v = 0.1 * n
    elif kind == "embedding":
        v = 0.5 * n
    elif kind == "id_bias_logit":
        v = n
    else:
        raise ValueError(f"no rule for {key} ({kind})")
    return np.asarray(v).astype(np.float32)


def _draw_module(rng: np.random.Generator, module: nn.Module, prefix: str = "") -> "OrderedDict[str, np.ndarray]":
    """Every state-dict tensor of `module` in its order; `prefix` selects the gain/bias rules."""
    kinds = _kinds(module)
    return OrderedDict((key, _draw(rng, prefix + key, kinds[key], tuple(t.shape)))
                       for key, t in module.state_dict().items())


def _as_torch(arrays, shapes) -> "OrderedDict[str, torch.Tensor]":
    return OrderedDict((k, torch.from_numpy(np.ascontiguousarray(a)).reshape(shapes[k])) for k, a in arrays.items())


def random_state_dict(seed: int, biased_interaction: bool = True,
                      config: SharpConfig = AV2) -> "OrderedDict[str, torch.Tensor]":
    """Model state dict (keys without 'model.') in official order."""
    return _random_state_dicts(seed, biased_interaction, config, multi_agent=False)[0]


def _random_state_dicts(seed: int, biased_interaction: bool, config: SharpConfig, multi_agent: bool):
    """(model state dict, consistency state dict or None), both without prefixes, official order."""
    model = SharpReference(config.with_(biased_interaction=True, multi_agent=multi_agent))
    template = model.state_dict()
    shapes = {k: tuple(t.shape) for k, t in template.items()}
    rng = np.random.default_rng(seed)
    # The single-agent tensors first, in the single-agent order: the same values as the SA checkpoint.
    sa_keys = [k for k in template if k != NEW_MODE_KEY]
    kinds = _kinds(model)
    drawn = {k: _draw(rng, k, kinds[k], shapes[k]) for k in sa_keys}
    consistency = None
    if multi_agent:
        drawn[NEW_MODE_KEY] = _draw(rng, NEW_MODE_KEY, kinds[NEW_MODE_KEY], shapes[NEW_MODE_KEY])
        cm = ConsistencyModule(config)
        cm_shapes = {k: tuple(t.shape) for k, t in cm.state_dict().items()}
        consistency = _as_torch(_draw_module(rng, cm, CONSISTENCY_PREFIX), cm_shapes)
    ordered = OrderedDict((k, drawn[k]) for k in template
                          if biased_interaction or not k.endswith("id_bias_logit"))
    return _as_torch(ordered, shapes), consistency


def random_ma_state_dict(seed: int, biased_interaction: bool = True,
                         config: SharpConfig = AV2) -> "OrderedDict[str, torch.Tensor]":
    """Multi-agent Lightning state dict: 'model.' keys (with decoder.new_mode_embed), then
    'consitency_module.' keys, the official order. Its model tensors other than
    new_mode_embed equal random_state_dict(seed, biased_interaction)."""
    model_sd, cm_sd = _random_state_dicts(seed, biased_interaction, config, multi_agent=True)
    out = OrderedDict((MODEL_PREFIX + k, v) for k, v in model_sd.items())
    out.update((CONSISTENCY_PREFIX + k, v) for k, v in cm_sd.items())
    return out


def state_dict_sha256(state_dict) -> str:
    """sha256 of the tensors' bytes (little-endian, C order) concatenated in state-dict order."""
    h = hashlib.sha256()
    for v in state_dict.values():
        h.update(np.ascontiguousarray(v.numpy()).astype(v.numpy().dtype.newbyteorder("<")).tobytes())
    return h.hexdigest()


def dataset_of(config: SharpConfig) -> str:
    """The official `dm` whose data a configuration uses (a custom one: its dataset preset's)."""
    if config.preset in ("av2", "av1", "nus"):
        return config.preset
    if config.history_features == 5:
        return "av2"
    return "nus" if config.num_actor_types == 7 else "av1"


def hyper_parameters(seed: int, biased_interaction: bool, config: SharpConfig = AV2,
                     multi_agent: bool = False) -> dict:
    hp = {
        "model": {
            "_target_": "src.model.sharp.Sharp",
            "embed_dim": config.embed_dim, "future_steps": config.future_steps,
            "encoder_depth": config.encoder_depth, "num_heads": config.num_heads,
            "mlp_ratio": config.mlp_ratio, "qkv_bias": False, "drop_path": 0.2,
            "use_stream_encoder": True, "use_stream_decoder": True, "use_target_context": True,
            "dual": True, "biased_interaction": biased_interaction, "dm": dataset_of(config), "k": config.num_modes,
        },
        "random_checkpoint": {"seed": seed, "generator": "sharp_codegen.random_checkpoint",
                              "generator_version": GENERATOR_VERSION},
    }
    if config.preset == "custom":
        # Sizes the official Sharp cannot take as arguments (its decoder fixes
        # D = 128, 8 heads, 3 rounds; target and interaction depths are fixed).
        hp["sharp_embedded_sizes"] = config.blob_config()
    if multi_agent:
        hp["model"]["ma"] = True
        hp["ma"] = True
        hp["consitency_module"] = {"_target_": "src.model.ma_consistency_module.GlobalConsistencyModule",
                                   "future_steps": config.future_steps}
        hp["random_checkpoint"]["multi_agent"] = True
    return hp


def random_checkpoint(seed: int, biased_interaction: bool = True, config: SharpConfig = AV2) -> dict:
    sd = random_state_dict(seed, biased_interaction, config)
    return {
        "state_dict": OrderedDict(("model." + k, v) for k, v in sd.items()),
        "epoch": 0,
        "global_step": 0,
        "pytorch-lightning_version": "2.4.0",
        "hyper_parameters": hyper_parameters(seed, biased_interaction, config),
    }


def random_ma_checkpoint(seed: int, biased_interaction: bool = True) -> dict:
    return {
        "state_dict": random_ma_state_dict(seed, biased_interaction),
        "epoch": 0,
        "global_step": 0,
        "pytorch-lightning_version": "2.4.0",
        "hyper_parameters": hyper_parameters(seed, biased_interaction, multi_agent=True),
    }


def write_random_checkpoint(path: str, seed: int, biased_interaction: bool = True,
                            multi_agent: bool = False, config: SharpConfig = AV2) -> str:
    """Write the checkpoint; returns the sha256 of its weights (state_dict_sha256).
    `config`: the preset or size set (single-agent; multi-agent is AV2 only)."""
    if multi_agent:
        if config != AV2:
            raise ValueError("multi-agent checkpoints exist for the AV2 preset only")
        ckpt = random_ma_checkpoint(seed, biased_interaction)
    else:
        ckpt = random_checkpoint(seed, biased_interaction, config)
    torch.save(ckpt, path)
    return state_dict_sha256(ckpt["state_dict"])
