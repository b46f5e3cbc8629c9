"""Multi-agent SHARP: one scene per step, its rows, the consistency module and
the memory overwrite.

`MultiAgentReference` has the state dict of the official
`StreamLightningModule(ma=True)`: `model.*` (the single-agent model plus
`decoder.new_mode_embed`) and `consitency_module.*` (sic), so an official MA
Lightning checkpoint loads into it strictly.

`ma_step` is one step of one scene, as the official streaming loop
(`validation_step`: Sharp, getScenario, consistency module, memory overwrite)
computes it for a batch that holds only this scene:
  1. every row is the single-agent forward in its own frame with its own
     memory; row 0 (the reference agent) starts the decoder from `mode_embed`,
     the others from `new_mode_embed`. A row whose memory is None runs as a
     first step even when other rows have memory (an agent that joined the row
     list late; the official code cannot do this, and equals us whenever the
     row list stays the same);
  2. the consistency module over the scene's rows;
  3. each row's memory is the one its forward wrote, except
     glo_y_hat := that row's world-level trajectories (consistency y_hat of the
     row, turned to world orientation with the row's own rotation, exactly as
     the SA memory write does) and x_mode := the row's consistency features.
The consistency module keeps no memory of its own.
"""
from typing import Dict, List, Optional, Sequence, Union

import torch
import torch.nn as nn

from .config import AV2_MA, SharpConfig
from .consistency import ConsistencyModule
from .geometry import world_oriented
from .model import SharpReference

MODEL_PREFIX = "model."
CONSISTENCY_PREFIX = "consitency_module."       # official spelling
ID_BIAS_KEY = MODEL_PREFIX + "scene_interact.inter_blocks.0.id_bias_logit"

Batch = Dict[str, torch.Tensor]
Memory = Optional[Dict[str, torch.Tensor]]


class MultiAgentReference(nn.Module):
    def __init__(self, config: SharpConfig = AV2_MA):
        super().__init__()
        config = config.with_(multi_agent=True)
        self.config = config
        self.model = SharpReference(config)
        self.consitency_module = ConsistencyModule(config)
        self.eval()


def load_ma_checkpoint(path_or_checkpoint, config: Optional[SharpConfig] = None) -> MultiAgentReference:
    """Official MA Lightning checkpoint (path or loaded dict) -> reference, strict keys.

    `biased_interaction` is decided by the checkpoint: on iff the id_bias_logit keys exist.
    """
    ckpt = path_or_checkpoint
    if isinstance(ckpt, str):
        ckpt = torch.load(ckpt, map_location="cpu")
    sd = ckpt["state_dict"] if "state_dict" in ckpt else ckpt
    ma = MultiAgentReference((config or AV2_MA).with_(biased_interaction=ID_BIAS_KEY in sd))
    ma.load_state_dict(sd, strict=True)
    return ma.eval()


# ------------------------------------------------------------------ rows
def split_rows(batch: Batch) -> List[Batch]:
    """An R-row batch -> R one-row batches (tensor keys with a leading R axis only)."""
    R = batch["origin"].shape[0]
    keys = [k for k, v in batch.items() if torch.is_tensor(v) and v.dim() > 0 and v.shape[0] == R]
    return [{k: batch[k][r:r + 1] for k in keys} for r in range(R)]


def _cat_if_same_shapes(dicts: Sequence[Dict[str, torch.Tensor]]) -> Optional[Dict[str, torch.Tensor]]:
    keys = list(dicts[0])
    for d in dicts[1:]:
        if list(d) != keys or any(d[k].shape != dicts[0][k].shape for k in keys):
            return None
    return {k: torch.cat([d[k] for d in dicts], dim=0) for k in keys}


def _row_forwards(model: SharpReference, rows: List[Batch], memories: List[Memory],
                  intermediates: bool) -> List[Dict[str, object]]:
    """Single-agent forward per row. Rows with the same kind of memory and equal padded
    shapes run as one batch (same results as row by row up to float summation order);
    with intermediates, row by row (some intermediates have no per-row leading axis)."""
    R = len(rows)
    outs: List[Optional[Dict[str, object]]] = [None] * R
    groups = [[r for r in range(R) if memories[r] is None], [r for r in range(R) if memories[r] is not None]]
    for group in groups:
        if not group:
            continue
        batch = None if intermediates else _cat_if_same_shapes([rows[r] for r in group])
        memory = None
        if memories[group[0]] is not None and batch is not None:
            memory = _cat_if_same_shapes([memories[r] for r in group])
            batch = batch if memory is not None else None
        if batch is None:        # shapes differ: one row at a time
            for r in group:
                outs[r] = _forward_rows(model, rows[r], memories[r], torch.tensor([r > 0]), intermediates)[0]
            continue
        new_modes = torch.tensor([r > 0 for r in group])
        for r, out in zip(group, _forward_rows(model, batch, memory, new_modes, intermediates)):
            outs[r] = out
    return outs


def _forward_rows(model, batch, memory, new_modes, intermediates) -> List[Dict[str, object]]:
    """One batched forward split back into per-row outputs (leading axis 1 kept)."""
    out = model(batch, memory, intermediates=intermediates, new_modes=new_modes)
    n = new_modes.shape[0]

    def take(v, i):
        if torch.is_tensor(v):
            return v[i:i + 1]
        if isinstance(v, dict):
            return {k: take(x, i) for k, x in v.items()}
        if isinstance(v, list):
            return [take(x, i) for x in v]
        return v
    return [take(out, i) for i in range(n)]


# ------------------------------------------------------------------ step
def ma_step(ma: MultiAgentReference, rows: Union[Batch, Sequence[Batch]], memories: Optional[Sequence[Memory]] = None,
            intermediates: bool = False) -> Dict[str, object]:
    """One step of one scene.

    rows: one R-row batch (official collate layout of one scene) or a list of R
    one-row batches; row 0 is the reference agent. memories: one per row (None =
    the row's first step); None = every row's first step.

    Returns
      y_hat [R,K,T_f,4], pi [R,K]          the rows' single-agent outputs
      rows                                 per-row single-agent output dicts (memory = as written by
                                           the forward, before the overwrite; inter with intermediates)
      world: y_hat [K,R,T_f,2], pi [K], x_mode [K,R,D] (+ inter)   the scene's worlds
      memories                             per-row memories for the next step (overwritten)
    """
    row_batches = split_rows(rows) if isinstance(rows, dict) else list(rows)
    R = len(row_batches)
    memories = [None] * R if memories is None else list(memories)
    if len(memories) != R:
        raise ValueError(f"{len(memories)} memories for {R} rows")
    valid = torch.cat([b["x_key_valid_mask"][:, 0] for b in row_batches])
    if not bool(valid.all()):
        # The official overwrite indexes rows with this mask and cannot handle a gap.
        raise ValueError("every row's own agent must be observed at the current frame")

    outs = _row_forwards(ma.model, row_batches, memories, intermediates)
    x_modes = torch.cat([o["memory"]["x_mode"] for o in outs]).unsqueeze(0)        # [1, R, K, D]
    origins = torch.cat([b["origin"] for b in row_batches]).unsqueeze(0)           # [1, R, 2]
    thetas = torch.cat([b["theta"] for b in row_batches]).unsqueeze(0)             # [1, R]
    y_hats = torch.cat([o["y_hat"] for o in outs])                                 # [R, K, T, 4]
    pis = torch.cat([o["pi"] for o in outs])                                       # [R, K]
    scene = ma.consitency_module(x_modes, origins, thetas, y_hats.unsqueeze(0), valid.unsqueeze(0),
                                 intermediates=intermediates)

    new_memories = []
    for r, o in enumerate(outs):
        mem = dict(o["memory"])
        mem["glo_y_hat"] = world_oriented(scene["y_hat"][:, :, r], mem["rot_mat"])   # [1, K, T, 2]
        mem["x_mode"] = scene["x_mode"][:, :, r]                                     # [1, K, D]
        new_memories.append(mem)

    world = {"y_hat": scene["y_hat"][0], "pi": scene["pi"][0], "x_mode": scene["x_mode"][0]}
    if intermediates:
        world["inter"] = scene["inter"]
    return {"y_hat": y_hats, "pi": pis, "rows": outs, "world": world, "memories": new_memories}


def run_ma_stream(ma: MultiAgentReference, batches: Sequence[Batch], intermediates: bool = False):
    """Consecutive steps of one scene whose rows stay the same; returns the list of ma_step outputs."""
    memories, outs = None, []
    for batch in batches:
        out = ma_step(ma, batch, memories, intermediates=intermediates)
        memories = out["memories"]
        outs.append(out)
    return outs
