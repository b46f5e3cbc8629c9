"""PyTorch reference of SHARP (Prutsch et al., CVPR 2026), eval mode, written
from the official implementation's behaviour (not its code), with the official
state-dict layout so official checkpoints load strictly. Everything the C++
engine computes is checked against this package, block by block."""
from .checkpoint import load_reference_checkpoint, model_state_dict
from .config import AV2, SharpConfig
from .model import BATCH_KEYS, MEMORY_KEYS, SharpReference

__all__ = ["AV2", "SharpConfig", "SharpReference", "load_reference_checkpoint", "model_state_dict",
           "MEMORY_KEYS", "BATCH_KEYS"]
