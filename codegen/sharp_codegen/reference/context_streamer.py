"""Instance-aware context streamer: current tokens attend to the memory scene.

* agent tokens attend to all memory tokens (agents and lanes), with attention bias
  `same_id * sigmoid(id_bias_logit) * 5` when `biased_interaction` is on;
* lane tokens attend to memory lanes only, without bias;
* padding tokens keep their pre-stream values.

Ids are compared in float32: agent ids (int64) and lane ids (float hashes) are
concatenated into one float32 tensor, and agent queries are compared with all
memory ids, lanes included. Padded agents carry id 0, the AV's id.
"""
from typing import Optional

import torch

from .interaction import InteractionModule


def token_ids(batch: dict) -> torch.Tensor:
    """[B, N + M] float32: agent ids then lane ids."""
    return torch.cat([batch["agent_ids"].to(torch.float32), batch["lane_ids"].to(torch.float32)], dim=1)


def stream_context(
    interact: InteractionModule,
    tokens: torch.Tensor,            # [B, S, D] with pos_embed
    valid: torch.Tensor,             # [B, S]
    is_agent: torch.Tensor,          # [B, S] bool (x_type_mask)
    ids: torch.Tensor,               # [B, S] float32
    memory_tokens: torch.Tensor,     # [B, Sm, D]
    memory_valid: torch.Tensor,      # [B, Sm]
    memory_is_agent: torch.Tensor,   # [B, Sm]
    memory_ids: torch.Tensor,        # [B, Sm] float32
    memory_pose: torch.Tensor,       # [B, 4]
    biased: bool,
) -> torch.Tensor:
    B, S, D = tokens.shape
    current_pose = torch.zeros_like(memory_pose)
    agents = tokens[is_agent].reshape(B, -1, D)
    lanes = tokens[~is_agent].reshape(B, -1, D)

    same: Optional[torch.Tensor] = None
    if biased:
        agent_ids = ids[is_agent].reshape(B, -1)
        same = agent_ids.unsqueeze(2) == memory_ids.unsqueeze(1)             # [B, N, Sm]
    new_agents = interact(agents, memory_tokens, current_pose, memory_pose,
                          key_padding_mask=~memory_valid, same_instance=same)

    memory_lanes = memory_tokens[~memory_is_agent].reshape(B, -1, D)
    memory_lanes_valid = memory_valid[~memory_is_agent].reshape(B, -1)
    new_lanes = interact(lanes, memory_lanes, current_pose, memory_pose, key_padding_mask=~memory_lanes_valid)

    streamed = torch.cat([new_agents, new_lanes], dim=1)
    return torch.where(valid.unsqueeze(-1), streamed, tokens)
