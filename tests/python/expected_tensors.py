"""Write the tensor values a blob converted from CHECKPOINT must hold.

Usage: expected_tensors.py CHECKPOINT OUT.expected

OUT is the float32 little-endian concatenation, in layout order, of every
tensor of the blob, computed here from the checkpoint without the converter's
code: tensors copied as they are, the lane encoder's BatchNorm folded by its
formula. The C++ round-trip test compares the loaded blob byte for byte.
A multi-agent checkpoint (it has `consitency_module.*` keys) gives the MA
layout; its consistency tensors keep their prefix in the blob.
"""
import sys

import numpy as np
import torch

from sharp_codegen import layout as L


def expected_tensors(ckpt_path):
    raw = torch.load(ckpt_path, map_location="cpu")["state_dict"]
    sd = {(k[len("model."):] if k.startswith("model.") else k): v.numpy() for k, v in raw.items()}
    multi_agent = any(k.startswith("consitency_module.") for k in raw)
    config = dict(L.AV2_MA if multi_agent else L.AV2)
    config["biased_interaction"] = int("scene_interact.inter_blocks.0.id_bias_logit" in sd)
    out = {}
    for name, _shape in L.resolved_table(config):
        out[name] = sd[name]
    for bn, conv in (("lane_embed.first_conv.1", "lane_embed.first_conv.0"),
                     ("lane_embed.second_conv.1", "lane_embed.second_conv.0")):
        g, b = sd[bn + ".weight"].astype(np.float64), sd[bn + ".bias"].astype(np.float64)
        m, v = sd[bn + ".running_mean"].astype(np.float64), sd[bn + ".running_var"].astype(np.float64)
        s = g / np.sqrt(v + 1e-5)
        out[conv + ".weight"] = (sd[conv + ".weight"].astype(np.float64) * s[:, None, None]).astype(np.float32)
        out[conv + ".bias"] = ((sd[conv + ".bias"].astype(np.float64) - m) * s + b).astype(np.float32)
    return config, out


def main():
    config, tensors = expected_tensors(sys.argv[1])
    with open(sys.argv[2], "wb") as f:
        for name, _ in L.resolved_table(config):
            f.write(np.ascontiguousarray(tensors[name], dtype="<f4").tobytes())


if __name__ == "__main__":
    main()
