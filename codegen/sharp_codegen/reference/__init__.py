"""PyTorch reference of SHARP (Prutsch et al., CVPR 2026), eval mode, written
from the official implementation's behaviour (not its code), with the official
state-dict layout so official checkpoints load strictly. Everything the C++
engine computes is checked against this package, block by block.
Single-agent: `SharpReference`; multi-agent: `MultiAgentReference` + `ma_step`."""
from .checkpoint import load_reference_checkpoint, model_state_dict
from .config import AV1, AV2, AV2_MA, CUSTOM_SMALL, NUS, PRESETS, SharpConfig, custom, from_blob_config
from .consistency import ConsistencyModule
from .model import BATCH_KEYS, MEMORY_KEYS, SharpReference
from .multi_agent import MultiAgentReference, load_ma_checkpoint, ma_step, run_ma_stream

__all__ = ["AV2", "AV2_MA", "AV1", "NUS", "CUSTOM_SMALL", "PRESETS", "custom", "from_blob_config", "SharpConfig", "SharpReference", "load_reference_checkpoint", "model_state_dict",
           "MEMORY_KEYS", "BATCH_KEYS", "ConsistencyModule", "MultiAgentReference", "load_ma_checkpoint",
           "ma_step", "run_ma_stream"]
