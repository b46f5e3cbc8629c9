"""The one description of the weight-blob layout.

Everything that must agree between the Python blob writer and the C++ loader
is derived from this file: the tensor table (names, symbolic shapes, the
feature flag that enables each tensor) and the configuration keys stored in
the blob header. `emit_cpp_layout.py` turns it into
`core/sharp/blob/layout.generated.h`; a test regenerates that header and
fails if it differs from the checked-in one.

Shapes are symbolic so that one table serves every preset: a dimension is a
(symbol, multiplier) pair, `("D", 3)` meaning 3*D, `("ONE", 512)` the literal
512. Tensor names are the official state-dict keys (without the `model.`
prefix); BatchNorm layers of the lane encoder are folded into the 1x1
convolution before them, so their tensors do not appear.

One table serves the single-agent (SA) and the multi-agent (MA) model: the
MA tensors (`decoder.new_mode_embed.weight` and the global consistency
module, whose names keep their official `consitency_module.` prefix, sic)
carry FEATURE_MULTI_AGENT and exist only when `multi_agent` is 1. Tensors
switched off are not part of a blob or of its layout signature, so SA blobs
are byte for byte what they were before the MA tensors were added.

Depths work the same way: the table lists the blocks of the layout's depths
(`SINGLE_AGENT`, the official ones, which are the most a configuration may
have), and a block's tensors carry `depth` = (config key, layer index): they
exist only when the configuration's depth is above the index. A shallower
custom network's blob therefore holds exactly its own blocks, and the AV2,
AV1 and nuScenes blobs hold every block. To allow deeper networks, raise the
depths of SINGLE_AGENT and regenerate the C++ header.
"""
from __future__ import annotations

import dataclasses
import functools
import re
from typing import Dict, List, Optional, Sequence, Tuple

FORMAT_VERSION = 1
MAGIC = b"SHARPWB\0"
# The single-file panel form: the same container, its GEMM weights stored as
# the panels the engine's GEMMs read (docs/blob_format.md, "The panel form").
PANEL_MAGIC = b"SHARPWP\0"
PANEL_WIDTH = 64  # = sharp::ops::kGemmPanel (a static_assert in C++ checks it)
ENDIAN_MARKER = 0x0A0B0C0D
ALIGNMENT = 64
HEADER_SIZE = 128
CONFIG_ENTRY_SIZE = 64
TENSOR_ENTRY_SIZE = 128
TENSOR_NAME_CAPACITY = 80
CONFIG_KEY_CAPACITY = 32
CONFIG_VALUE_CAPACITY = 24
MAX_DIMS = 4
MAX_CONFIG_ENTRIES = 64
MAX_TENSORS = 1024

DTYPE_F32 = 1
DTYPE_F32_PANELS = 2  # a GEMM weight [dims[0] x rest] as float32 panels (panel form only)

# Config value types.
TYPE_INT = 1
TYPE_FLOAT = 2
TYPE_STRING = 3

# Symbols a dimension may refer to; each is a key of the model configuration.
SYMBOLS = {
    "ONE": None,             # literal: the multiplier is the size
    "D": "embed_dim",
    "K": "num_modes",
    "TF": "future_steps",
    "HID": "mlp_hidden",     # embed_dim * mlp_ratio
    "ACT": "actor_types",
    "HIN": "hist_features",  # input width of h_proj (features + timestep)
    "POSE": "pose_features",  # NeRF encoding of the 4-d memory pose: 48
}

Dim = Tuple[str, int]


@dataclasses.dataclass(frozen=True)
class ConfigKey:
    name: str
    type: int
    doc: str


# Configuration keys stored in every blob, in this order. The C++ loader
# compares each with the compiled configuration.
CONFIG_KEYS: List[ConfigKey] = [
    ConfigKey("preset", TYPE_STRING, "dataset preset: av2, av1 or nus"),
    ConfigKey("embed_dim", TYPE_INT, "D, token width"),
    ConfigKey("num_heads", TYPE_INT, "attention heads"),
    ConfigKey("mlp_hidden", TYPE_INT, "hidden width of every transformer MLP"),
    ConfigKey("num_modes", TYPE_INT, "K, predicted modes"),
    ConfigKey("future_steps", TYPE_INT, "T_f, predicted steps"),
    ConfigKey("history_steps", TYPE_INT, "T_h, observed steps per window"),
    ConfigKey("actor_types", TYPE_INT, "rows of actor_type_embed"),
    ConfigKey("hist_features", TYPE_INT, "input width of h_proj"),
    ConfigKey("pose_features", TYPE_INT, "NeRF pose encoding width (MLN input)"),
    ConfigKey("lane_points", TYPE_INT, "points per lane centerline"),
    ConfigKey("encoder_depth", TYPE_INT, "agent-encoder and scene-encoder blocks"),
    ConfigKey("decoder_depth", TYPE_INT, "decoder rounds"),
    ConfigKey("target_depth", TYPE_INT, "target-centric encoder blocks"),
    ConfigKey("interaction_depth", TYPE_INT, "InterBlocks per interaction module"),
    ConfigKey("target_offset", TYPE_INT, "index of the target endpoint in the previous prediction"),
    ConfigKey("biased_interaction", TYPE_INT, "1: learned same-instance attention bias"),
    ConfigKey("multi_agent", TYPE_INT, "1: multi-agent checkpoint"),
    ConfigKey("frame_rate", TYPE_FLOAT, "seconds between observation frames"),
    ConfigKey("radius", TYPE_FLOAT, "scene radius in metres"),
]

# Feature flags that switch tensors on or off.
FEATURE_ALWAYS = 0
FEATURE_BIASED_INTERACTION = 1
FEATURE_MULTI_AGENT = 2
FEATURES = {FEATURE_ALWAYS: "always", FEATURE_BIASED_INTERACTION: "biased_interaction",
            FEATURE_MULTI_AGENT: "multi_agent"}

# Checkpoint prefix of the MA consistency module (official spelling), kept in
# the blob's tensor names so that they cannot collide with Sharp's own keys.
CONSISTENCY_PREFIX = "consitency_module."


@dataclasses.dataclass(frozen=True)
class TensorSpec:
    name: str
    dims: Tuple[Dim, ...]
    feature: int = FEATURE_ALWAYS
    folded_from: Optional[str] = None  # BatchNorm prefix folded into this tensor
    depth: Optional[Tuple[str, int]] = None  # (depth config key, layer index): exists if depth > index
    gemm: bool = False  # a weight the GEMMs multiply with: stored as panels in the panel form


def _lit(n: int) -> Dim:
    return ("ONE", n)


def _sym(s: str, mul: int = 1) -> Dim:
    return (s, mul)


D = _sym("D")


def _linear(prefix: str, out: Dim, inp: Dim, bias: bool = True) -> List[TensorSpec]:
    t = [TensorSpec(prefix + ".weight", (out, inp), gemm=True)]
    if bias:
        t.append(TensorSpec(prefix + ".bias", (out,)))
    return t


def _norm(prefix: str) -> List[TensorSpec]:
    return [TensorSpec(prefix + ".weight", (D,)), TensorSpec(prefix + ".bias", (D,))]


def _attention(prefix: str) -> List[TensorSpec]:
    return [
        TensorSpec(prefix + ".in_proj_weight", (_sym("D", 3), D), gemm=True),
        TensorSpec(prefix + ".in_proj_bias", (_sym("D", 3),)),
    ] + _linear(prefix + ".out_proj", D, D)


def _mlp(prefix: str) -> List[TensorSpec]:
    return _linear(prefix + ".fc1", _sym("HID"), D) + _linear(prefix + ".fc2", D, _sym("HID"))


def _block(prefix: str, cross: bool = False) -> List[TensorSpec]:
    """Pre-norm transformer block; `cross` adds the decoder's key/value norms."""
    t = _norm(prefix + ".norm1")
    if cross:
        t += _norm(prefix + ".normkv") + _norm(prefix + ".normk")
    t += _attention(prefix + ".attn") + _norm(prefix + ".norm2") + _mlp(prefix + ".mlp")
    return t


def _inter_block(prefix: str, with_bias: bool) -> List[TensorSpec]:
    t = _norm(prefix + ".norm1") + _attention(prefix + ".attn") + _norm(prefix + ".norm2") + _mlp(prefix + ".mlp")
    if with_bias:
        t.append(TensorSpec(prefix + ".id_bias_logit", (), FEATURE_BIASED_INTERACTION))
    return t


def _mln(prefix: str) -> List[TensorSpec]:
    return (_linear(prefix + ".reduce.0", D, _sym("POSE"))
            + _linear(prefix + ".gamma", D, D) + _linear(prefix + ".beta", D, D))


def _interaction(prefix: str, depth: int, with_bias: bool) -> List[TensorSpec]:
    t = _mln(prefix + ".mln")
    for i in range(depth):
        t += _inter_block(f"{prefix}.inter_blocks.{i}", with_bias)
    return t


def _embed_mlp(prefix: str, inp: Dim) -> List[TensorSpec]:
    """Linear -> GELU -> Linear, as pos_embed, traj_embed and friends."""
    return _linear(prefix + ".0", D, inp) + _linear(prefix + ".2", D, D)


def _lane_encoder(prefix: str) -> List[TensorSpec]:
    # Conv1d weights keep their [out, in, 1] shape; the BatchNorm after
    # conv 0 of each stage is folded into it.
    return [
        TensorSpec(prefix + ".first_conv.0.weight", (_lit(128), _lit(3), _lit(1)), folded_from=prefix + ".first_conv.1",
                   gemm=True),
        TensorSpec(prefix + ".first_conv.0.bias", (_lit(128),), folded_from=prefix + ".first_conv.1"),
        TensorSpec(prefix + ".first_conv.3.weight", (_lit(256), _lit(128), _lit(1)), gemm=True),
        TensorSpec(prefix + ".first_conv.3.bias", (_lit(256),)),
        TensorSpec(prefix + ".second_conv.0.weight", (_lit(256), _lit(512), _lit(1)),
                   folded_from=prefix + ".second_conv.1", gemm=True),
        TensorSpec(prefix + ".second_conv.0.bias", (_lit(256),), folded_from=prefix + ".second_conv.1"),
        TensorSpec(prefix + ".second_conv.3.weight", (D, _lit(256), _lit(1)), gemm=True),
        TensorSpec(prefix + ".second_conv.3.bias", (D,)),
    ]


@dataclasses.dataclass(frozen=True)
class Architecture:
    """The depths that fix which tensors exist (the rest is symbolic)."""
    encoder_depth: int = 4
    decoder_depth: int = 3
    target_depth: int = 2
    interaction_depth: int = 2
    consistency_depth1: int = 3  # GlobalConsistencyModule.blocks1 (all tokens of a scene)
    consistency_depth2: int = 3  # GlobalConsistencyModule.blocks2 (per world, across agents)
    name: str = "sharp"


SINGLE_AGENT = Architecture()  # the official depths; the MA tensors are feature-gated in it


# Depth config keys, in the order of the C++ enum DepthKey (after kNone).
DEPTH_KEYS = ("encoder_depth", "decoder_depth", "target_depth", "interaction_depth")

# Which blocks each depth counts (name prefix -> depth key). The consistency
# module's depths are not configuration keys: its blocks are always there.
_DEPTH_PATTERNS = (
    (re.compile(r"^(?:h_embed|blocks)\.(\d+)\."), "encoder_depth"),
    (re.compile(r"^decoder\.(?:lane_blks|target_blks)\.(\d+)\."), "decoder_depth"),
    (re.compile(r"^target_blocks\.(\d+)\."), "target_depth"),
    (re.compile(r"^(?:scene_interact|traj_interact)\.inter_blocks\.(\d+)\."), "interaction_depth"),
)


def _with_depth(spec: TensorSpec) -> TensorSpec:
    for pattern, key in _DEPTH_PATTERNS:
        m = pattern.match(spec.name)
        if m:
            return dataclasses.replace(spec, depth=(key, int(m.group(1))))
    return spec


def _ma(specs: List[TensorSpec]) -> List[TensorSpec]:
    return [dataclasses.replace(s, feature=FEATURE_MULTI_AGENT) for s in specs]


def _consistency_module(prefix: str, arch: Architecture) -> List[TensorSpec]:
    """GlobalConsistencyModule (ma_consistency_module.py), official key order."""
    t = [TensorSpec(prefix + "actor_type_embed", (_lit(3), D))]  # reference / moving / standing
    t += _embed_mlp(prefix + "pos_embed", _lit(4))
    for i in range(arch.consistency_depth1):
        t += _block(f"{prefix}blocks1.{i}")
    for i in range(arch.consistency_depth2):
        t += _block(f"{prefix}blocks2.{i}")
    t += _norm(prefix + "norm")
    t += (_linear(prefix + "loc.0", _lit(256), D) + _linear(prefix + "loc.2", D, _lit(256))
          + _linear(prefix + "loc.4", _sym("TF", 2), D))
    t += (_linear(prefix + "pi.0", _lit(256), D) + _linear(prefix + "pi.2", D, _lit(256))
          + _linear(prefix + "pi.4", _lit(1), D))
    return _ma(t)


def tensor_table(arch: Architecture = SINGLE_AGENT) -> List[TensorSpec]:
    """Every tensor of the model, in blob order (paper order: encoders,
    embeddings, streamer, scene encoder, target-centric encoder, decoder,
    auxiliary head, relay; then the MA consistency module)."""
    t: List[TensorSpec] = []
    t += _linear("h_proj", D, _sym("HIN"))
    for i in range(arch.encoder_depth):
        t += _block(f"h_embed.{i}")
    t += _lane_encoder("lane_embed")
    t += _embed_mlp("pos_embed", _lit(4))
    t += [TensorSpec("actor_type_embed", (_sym("ACT"), D)),
          TensorSpec("lane_type_embed", (_lit(1), _lit(1), D))]
    t += _interaction("scene_interact", arch.interaction_depth, with_bias=True)
    for i in range(arch.encoder_depth):
        t += _block(f"blocks.{i}")
    t += _norm("norm")
    t += _embed_mlp("target_pos_embed", _lit(4))
    for i in range(arch.target_depth):
        t += _block(f"target_blocks.{i}")
    t += _norm("target_norm")
    t += _embed_mlp("target_center_embed", _lit(2))
    t += [TensorSpec("decoder.mode_embed.weight", (_sym("K"), D)),
          # MA: the queries of every row but a scene's first (reference) one.
          TensorSpec("decoder.new_mode_embed.weight", (_sym("K"), D), FEATURE_MULTI_AGENT)]
    for i in range(arch.decoder_depth):
        t += _block(f"decoder.lane_blks.{i}", cross=True)
    for i in range(arch.decoder_depth):
        t += _block(f"decoder.target_blks.{i}", cross=True)
    t += _linear("decoder.pi.0", _sym("D", 2), D) + _linear("decoder.pi.2", _lit(1), _sym("D", 2))
    t += _linear("decoder.loc.0", _sym("D", 2), D) + _linear("decoder.loc.2", _sym("TF", 2), _sym("D", 2))
    t += _linear("dense_predictor.0", _lit(256), D) + _linear("dense_predictor.2", _sym("TF", 2), _lit(256))
    t += _interaction("traj_interact", arch.interaction_depth, with_bias=False)
    t += _embed_mlp("traj_embed", _sym("TF", 2))
    t += (_linear("stream_loc.0", _lit(256), D) + _linear("stream_loc.2", D, _lit(256))
          + _linear("stream_loc.4", _sym("TF", 2), D))
    t += _consistency_module(CONSISTENCY_PREFIX, arch)
    t = [_with_depth(s) for s in t]
    names = [s.name for s in t]
    assert len(names) == len(set(names)), "duplicate tensor names in layout"
    assert all(len(n) < TENSOR_NAME_CAPACITY for n in names)
    return t


# BatchNorm layers folded away by the converter: prefix -> conv prefix.
FOLDED_BATCHNORMS = {
    "lane_embed.first_conv.1": "lane_embed.first_conv.0",
    "lane_embed.second_conv.1": "lane_embed.second_conv.0",
}
BATCHNORM_EPS = 1e-5


def resolve_dims(dims: Sequence[Dim], config: Dict[str, object]) -> Tuple[int, ...]:
    out = []
    for sym, mul in dims:
        if sym == "ONE":
            out.append(mul)
        else:
            out.append(int(config[SYMBOLS[sym]]) * mul)
    return tuple(out)


def enabled(spec: TensorSpec, config: Dict[str, object]) -> bool:
    if spec.depth is not None and not int(config[spec.depth[0]]) > spec.depth[1]:
        return False
    if spec.feature == FEATURE_BIASED_INTERACTION:
        return bool(config["biased_interaction"])
    if spec.feature == FEATURE_MULTI_AGENT:
        return bool(config["multi_agent"])
    return True


def check_depths(config: Dict[str, object], arch: Architecture = SINGLE_AGENT) -> None:
    """ValueError unless every depth of `config` is 1 .. the layout's."""
    for key in DEPTH_KEYS:
        v, most = int(config[key]), getattr(arch, key)
        if not 1 <= v <= most:
            raise ValueError(f"{key} = {v}: the blob layout allows 1 .. {most} "
                             f"(raise it in layout.SINGLE_AGENT and regenerate)")


def resolved_table(config: Dict[str, object], arch: Architecture = SINGLE_AGENT):
    """[(name, shape)] of the tensors a blob for `config` holds, in order."""
    check_depths(config, arch)
    return [(s.name, resolve_dims(s.dims, config)) for s in tensor_table(arch) if enabled(s, config)]


@functools.lru_cache(maxsize=None)
def gemm_names(arch: Architecture = SINGLE_AGENT) -> frozenset:
    """Names of the GEMM weights: the tensors the panel form stores as panels."""
    return frozenset(s.name for s in tensor_table(arch) if s.gemm)


# Presets: the configuration of each official model family.
AV2 = {
    "preset": "av2", "embed_dim": 128, "num_heads": 8, "mlp_hidden": 512, "num_modes": 6,
    "future_steps": 100, "history_steps": 10, "actor_types": 4, "hist_features": 5,
    "pose_features": 48, "lane_points": 20, "encoder_depth": 4, "decoder_depth": 3,
    "target_depth": 2, "interaction_depth": 2, "target_offset": 59, "biased_interaction": 1,
    "multi_agent": 0, "frame_rate": 0.1, "radius": 150.0,
}
# The official AV2 multi-agent model (conf/model/Sharp_ma.yaml): the AV2 Sharp
# plus new_mode_embed and the consistency module.
AV2_MA = dict(AV2, multi_agent=1)
# conf/model/Sharp_av1.yaml (dm = av1) with av1_stream.yaml: 5-step windows,
# 45 future steps, no speed feature, 10-point AV1 centerlines.
AV1 = dict(AV2, preset="av1", future_steps=45, history_steps=5, hist_features=4, lane_points=10,
           target_offset=29)
# conf/model/Sharp_nus.yaml (dm = nus) with nus_stream.yaml: 2-step windows at
# 2 Hz, 16 future steps, K = 5, 7 actor-type rows, 100 m.
NUS = dict(AV2, preset="nus", num_modes=5, future_steps=16, history_steps=2, actor_types=7, hist_features=4,
           target_offset=11, frame_rate=0.5, radius=100.0)
PRESETS = {"av2": AV2, "av2_ma": AV2_MA, "av1": AV1, "nus": NUS}

# Keys whose values are network or data sizes (a blob whose sizes differ from
# the engine's is refused with kBlobSizeMismatch, before other differences).
SIZE_KEYS = ("embed_dim", "num_heads", "mlp_hidden", "num_modes", "future_steps", "history_steps",
             "actor_types", "hist_features", "pose_features", "lane_points", "encoder_depth",
             "decoder_depth", "target_depth", "interaction_depth", "target_offset")


def fnv1a64(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def layout_signature(config: Dict[str, object], arch: Architecture = SINGLE_AGENT, panel: int = 0) -> bytes:
    """Canonical text of the resolved table; its FNV-1a hash goes in the header.
    `panel` > 0: the panel form of that width, whose GEMM weights read `p<panel>`."""
    gemm = gemm_names(arch) if panel else frozenset()
    lines = [f"{n}:{f'p{panel}' if n in gemm else 'f32'}:{'x'.join(str(d) for d in shape)}"
             for n, shape in resolved_table(config, arch)]
    return ("\n".join(lines) + "\n").encode()
