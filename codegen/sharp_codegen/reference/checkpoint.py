"""Load an official-format checkpoint ({'state_dict': {'model.' + key: tensor}})."""
from typing import Dict, Optional

import torch

from .config import AV2, SharpConfig
from .model import SharpReference

PREFIX = "model."
ID_BIAS_KEY = "scene_interact.inter_blocks.0.id_bias_logit"


def model_state_dict(checkpoint: dict) -> Dict[str, torch.Tensor]:
    """The `model.*` entries without the prefix (a Lightning checkpoint may hold other modules)."""
    sd = checkpoint["state_dict"] if "state_dict" in checkpoint else checkpoint
    return {k[len(PREFIX):]: v for k, v in sd.items() if k.startswith(PREFIX)}


def load_reference_checkpoint(path: str, config: Optional[SharpConfig] = None) -> SharpReference:
    """Build the reference for the checkpoint and load it strictly.

    `biased_interaction` is decided by the checkpoint: on iff the id_bias_logit keys exist.
    """
    ckpt = torch.load(path, map_location="cpu")
    sd = model_state_dict(ckpt)
    if config is None:  # the sizes the converter detects (preset from shapes / hyper_parameters)
        from ..convert import infer_config
        from .config import from_blob_config
        config = from_blob_config(infer_config({k: v.detach().numpy() for k, v in sd.items()},
                                               hyper_parameters=ckpt.get("hyper_parameters")))
    config = config.with_(biased_interaction=ID_BIAS_KEY in sd)
    model = SharpReference(config)
    model.load_state_dict(sd, strict=True)
    return model.eval()
