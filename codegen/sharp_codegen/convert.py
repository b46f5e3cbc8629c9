"""Official SHARP checkpoint -> weight blob.

Reads a PyTorch Lightning checkpoint (`{'state_dict': {'model.' + key: ...}}`),
checks its keys strictly against the layout, infers the configuration from
the tensor shapes, folds the lane encoder's BatchNorms into their
convolutions and writes the blob.

Multi-agent (MA) checkpoints (`StreamLightningModule(ma=True)`) also hold
`model.decoder.new_mode_embed.weight` and the consistency module under
`consitency_module.` (sic). The variant is inferred from the keys: any MA
key makes it an MA checkpoint, which must then hold every MA key (431
entries, 429 without the biased interaction); the blob records
`multi_agent = 1`.

Anything that cannot be converted exactly is a ConvertError naming the key:
missing or extra keys, wrong shapes or dtypes, non-tensor values, NaN or
infinity in any float tensor read (BatchNorm statistics included) or in the
folded convolutions, and files that are not Lightning checkpoints.
"""
from __future__ import annotations

import pickle
import types
from typing import Dict, Tuple

import numpy as np

from . import blob as B
from . import layout as L


class ConvertError(ValueError):
    pass


class _Placeholder:
    """Stands in for classes a checkpoint pickles that are not installed here
    (Lightning callbacks, omegaconf configs...): only `state_dict` is used."""

    def __init__(self, *args, **kwargs):
        pass

    def __setstate__(self, state):
        self.state = state


class _TolerantUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        try:
            return super().find_class(module, name)
        except (ImportError, AttributeError):
            return _Placeholder


# A copy of the pickle module whose Unpickler is the tolerant one.
_tolerant_pickle = types.ModuleType("sharp_tolerant_pickle")
_tolerant_pickle.__dict__.update({k: v for k, v in pickle.__dict__.items() if not k.startswith("__")})
_tolerant_pickle.Unpickler = _TolerantUnpickler


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _torch_load_tolerant(path: str):
    import torch
    import torch.serialization as ts
    # A path that cannot be read is the caller's OSError; anything torch or
    # pickle raise on the contents means "not a checkpoint".
    with open(path, "rb"):
        pass
    # torch 1.13 ignores `pickle_module` unless weights_only is set (it
    # reassigns it to its global `pickle`), so swap that global for the call.
    saved = ts.pickle
    ts.pickle = _tolerant_pickle
    try:
        return torch.load(path, map_location="cpu", pickle_module=_tolerant_pickle)
    except Exception as e:  # torch/pickle raise many types for foreign files
        raise ConvertError(f"{path}: not a PyTorch checkpoint ({type(e).__name__}: "
                           f"{_one_line(e)[:200]})") from None
    finally:
        ts.pickle = saved


def load_checkpoint_state(path: str, hyper_parameters_out: dict = None) -> Dict[str, np.ndarray]:
    """The network tensors of a checkpoint, as numpy, keyed by blob name:
    `model.*` without the prefix, `consitency_module.*` as they are. Other
    entries of the state dict (none in official checkpoints) are ignored.
    `hyper_parameters_out` (a dict) receives the checkpoint's hyper_parameters."""
    import torch
    ckpt = _torch_load_tolerant(path)
    if hyper_parameters_out is not None and isinstance(ckpt, dict) and isinstance(ckpt.get("hyper_parameters"), dict):
        hyper_parameters_out.update(ckpt["hyper_parameters"])
    if not isinstance(ckpt, dict) or not isinstance(ckpt.get("state_dict"), dict):
        raise ConvertError(f"{path}: not a Lightning checkpoint (no 'state_dict' dict)")
    out: Dict[str, np.ndarray] = {}
    for k, v in ckpt["state_dict"].items():
        if not isinstance(k, str):
            continue
        if k.startswith("model."):
            name = k[len("model."):]
        elif k.startswith(L.CONSISTENCY_PREFIX):
            name = k
        else:
            continue
        if not isinstance(v, torch.Tensor):
            raise ConvertError(f"{name}: a {type(v).__name__}, not a tensor")
        try:
            out[name] = v.detach().cpu().numpy()
        except (TypeError, RuntimeError):  # bfloat16, sparse, quantised...: no numpy view
            raise ConvertError(f"{name}: dtype {v.dtype} ({v.layout}), expected torch.float32") from None
    return out


def is_multi_agent(state: Dict[str, np.ndarray]) -> bool:
    """Any multi-agent key makes the checkpoint multi-agent (the strict key
    check then asks for all of them)."""
    return "decoder.new_mode_embed.weight" in state or any(k.startswith(L.CONSISTENCY_PREFIX) for k in state)


def variant_name(config: Dict[str, object]) -> str:
    return "multi-agent" if config["multi_agent"] else "single-agent"


# Sizes a checkpoint's shapes cannot tell: the heads (in_proj is [3D, D] for
# any head count) and the data sizes (T_h, lane points, frame, radius). They
# come from --preset / --num-heads, else from the checkpoint's Lightning
# hyper_parameters (model.num_heads, model.dm) when present, else from the
# preset the shapes point to.
_DATASET_BY_DM = {"av2": "av2", "av1": "av1", "nus": "nus"}


def _count_blocks(state: Dict[str, np.ndarray], prefix: str) -> int:
    n = 0
    while any(k.startswith(f"{prefix}.{n}.") for k in state):
        n += 1
    return n


def detect_dataset(hin: int, actors: int) -> str:
    """The official preset whose data a checkpoint was trained on, from the shapes:
    h_proj input 5 -> av2 (speed feature); 4 with 7 actor types -> nus; 4 with 4 -> av1."""
    if hin == 5 and actors == 4:
        return "av2"
    if hin == 4 and actors == 7:
        return "nus"
    if hin == 4 and actors == 4:
        return "av1"
    raise ConvertError(f"no preset for h_proj input {hin} / {actors} actor types "
                       "(av2: 5 / 4, av1: 4 / 4, nus: 4 / 7); pass --preset")


def infer_config(state: Dict[str, np.ndarray], preset: str = None, num_heads: int = None,
                 hyper_parameters: dict = None) -> Dict[str, object]:
    """Configuration implied by the tensor shapes and key counts.

    The dataset preset (av2/av1/nus) follows from h_proj's input width and the
    actor-type rows unless `preset` names it; every size the shapes give (D,
    K, T_f, MLP width, actor types, depths) is taken from them. A checkpoint
    whose sizes all equal its preset's is that preset; any other is
    "custom" over that preset's data."""
    try:
        d = state["h_proj.weight"].shape[0]
        hin = state["h_proj.weight"].shape[1]
        actors = state["actor_type_embed"].shape[0]
        k = state["decoder.mode_embed.weight"].shape[0]
        tf = state["decoder.loc.2.weight"].shape[0] // 2
        hid = state["blocks.0.mlp.fc1.weight"].shape[0]
        pose = state["scene_interact.mln.reduce.0.weight"].shape[1]
    except KeyError as e:
        raise ConvertError(f"checkpoint lacks {e}") from None
    except IndexError:
        raise ConvertError("cannot infer the configuration: a tensor of h_proj, actor_type_embed, "
                           "decoder.mode_embed, decoder.loc.2, blocks.0.mlp.fc1 or "
                           "scene_interact.mln.reduce.0 has too few dimensions") from None
    hp = (hyper_parameters or {}).get("model", {}) if isinstance(hyper_parameters, dict) else {}
    if not isinstance(hp, dict):
        hp = {}
    if preset is None and hp.get("dm") in _DATASET_BY_DM:
        preset = _DATASET_BY_DM[hp["dm"]]
    dataset = preset if preset is not None else detect_dataset(hin, actors)
    if dataset not in ("av2", "av1", "nus"):
        raise ConvertError(f"--preset {dataset}: one of av2, av1, nus (the data a custom network was trained on)")
    if num_heads is None and isinstance(hp.get("num_heads"), int):
        num_heads = hp["num_heads"]
    official = L.PRESETS[dataset]
    config = dict(official)
    config.update(embed_dim=d, hist_features=hin, actor_types=actors, num_modes=k, future_steps=tf,
                  mlp_hidden=hid, pose_features=pose,
                  encoder_depth=_count_blocks(state, "h_embed"),
                  decoder_depth=_count_blocks(state, "decoder.lane_blks"),
                  target_depth=_count_blocks(state, "target_blocks"),
                  interaction_depth=_count_blocks(state, "scene_interact.inter_blocks"),
                  biased_interaction=int("scene_interact.inter_blocks.0.id_bias_logit" in state),
                  multi_agent=int(is_multi_agent(state)))
    if num_heads is not None:
        if num_heads < 1 or d % num_heads != 0:
            raise ConvertError(f"num_heads {num_heads} does not divide embed_dim {d}")
        config["num_heads"] = num_heads
    try:
        L.check_depths(config)
    except ValueError as e:
        raise ConvertError(str(e)) from None
    if hin != official["hist_features"]:
        raise ConvertError(f"h_proj input {hin} does not match preset {dataset} "
                           f"({official['hist_features']} history features)")
    if not 4 <= config["target_offset"] < tf:
        raise ConvertError(f"future_steps {tf} leaves no endpoint {config['target_offset']} "
                           f"(preset {dataset} uses it as the target offset)")
    sizes = [kk for kk in L.SIZE_KEYS]
    config["preset"] = dataset if all(config[kk] == official[kk] for kk in sizes) else "custom"
    return config


def expected_state_keys(config: Dict[str, object]) -> Dict[str, Tuple[int, ...]]:
    """The checkpoint keys and shapes the layout implies (BatchNorms included)."""
    keys = dict(L.resolved_table(config))
    for bn, conv in L.FOLDED_BATCHNORMS.items():
        c = keys[conv + ".bias"][0]
        for p in ("weight", "bias", "running_mean", "running_var"):
            keys[f"{bn}.{p}"] = (c,)
        keys[f"{bn}.num_batches_tracked"] = ()
    return keys


def fold_batchnorm(w, b, gamma, beta, mean, var, eps=L.BATCHNORM_EPS):
    """Conv1d(k=1) followed by eval-mode BatchNorm1d -> one Conv1d. In float64, rounded once.
    A non-positive var + eps or a float32 overflow gives non-finite values
    (without numpy warnings): the caller checks."""
    with np.errstate(all="ignore"):
        scale = gamma.astype(np.float64) / np.sqrt(var.astype(np.float64) + eps)
        w2 = w.astype(np.float64) * scale.reshape((-1,) + (1,) * (w.ndim - 1))
        b2 = (b.astype(np.float64) - mean.astype(np.float64)) * scale + beta.astype(np.float64)
        return w2.astype(np.float32), b2.astype(np.float32)


def _first_non_finite(a: np.ndarray) -> str:
    """'' when every value is finite, else where the first bad one is."""
    bad = ~np.isfinite(a)
    if not bad.any():
        return ""
    idx = np.unravel_index(int(np.argmax(bad)), a.shape) if a.ndim else ()
    return f"{int(bad.sum())} non-finite value(s), the first {a[idx]} at index {tuple(int(i) for i in idx)}"


def convert_state(state: Dict[str, np.ndarray], preset: str = None, num_heads: int = None,
                  hyper_parameters: dict = None):
    """(config, tensors) for the blob, after strict key and shape checks."""
    config = infer_config(state, preset, num_heads, hyper_parameters)
    expected = expected_state_keys(config)
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    if missing or unexpected:
        raise ConvertError(f"checkpoint keys differ from the {variant_name(config)} model: "
                           f"missing {missing[:8]}, unexpected {unexpected[:8]}")
    for k, shape in expected.items():
        if tuple(state[k].shape) != tuple(shape):
            raise ConvertError(f"{k}: shape {tuple(state[k].shape)} != expected {shape}")
        if k.endswith("num_batches_tracked"):
            continue  # an int64 counter eval mode never reads
        if state[k].dtype != np.float32:
            raise ConvertError(f"{k}: dtype {state[k].dtype}, expected float32")
        # Every float the model reads, BatchNorm statistics included: a NaN
        # would reach the outputs of every step (and the engine's step checks
        # only its inputs).
        where = _first_non_finite(state[k])
        if where:
            raise ConvertError(f"{k}: {where}")
    tensors = {n: state[n] for n, _ in L.resolved_table(config)}
    for bn, conv in L.FOLDED_BATCHNORMS.items():
        tensors[conv + ".weight"], tensors[conv + ".bias"] = fold_batchnorm(
            state[conv + ".weight"], state[conv + ".bias"], state[bn + ".weight"], state[bn + ".bias"],
            state[bn + ".running_mean"], state[bn + ".running_var"])
        for p in (".weight", ".bias"):
            where = _first_non_finite(tensors[conv + p])
            if where:
                raise ConvertError(f"{conv}{p} folded with {bn}: {where} (running_var + eps <= 0, "
                                   "or beyond float32)")
    return config, tensors


def convert_file(ckpt_path: str, preset: str = None, num_heads: int = None) -> Tuple[bytes, Dict[str, object]]:
    hp: dict = {}
    state = load_checkpoint_state(ckpt_path, hp)
    config, tensors = convert_state(state, preset, num_heads, hp)
    return B.write_blob(tensors, config), config
