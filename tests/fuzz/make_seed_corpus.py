#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpora (tests/data/fuzz_corpus/<target>/).

    PYTHONPATH=tests/python python3 tests/fuzz/make_seed_corpus.py AV2.scenario BLOB_DIR [OUT_DIR]

AV2.scenario: the test scenario imported by codegen/av2-import (as tests/python/
test_replay.py makes it); BLOB_DIR: the fixture blobs of tests/make_test_blobs.sh
(rt_seed1.bin, rt_ma_seed4.bin). The seeds are small on purpose: libFuzzer's
default maximum input length follows the largest seed. The files are committed;
rerun this only when a format or a decoder (tests/fuzz/fuzz_scene.h) changes.
"""
import os
import struct
import sys

import scenario_file  # tests/python: the reference reader checks every scenario seed


def write(out, target, name, data):
    d = os.path.join(out, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode("ascii"))


def cut_scenario(text, first_step=40, last_step=60, others=2, lanes=4):
    """The AV2 scenario with the focal, scored and AV tracks plus `others` more,
    states of timesteps [first_step, last_step) only, and the first `lanes` lanes."""
    lines = text.split("\n")
    assert lines[-1] == "" and lines[-2] == "end"
    i = 0
    head = []
    while not lines[i].startswith("tracks "):
        head.append(lines[i])
        i += 1
    focal = next(l.split()[1] for l in head if l.startswith("focal_track "))
    av = next(l.split()[1] for l in head if l.startswith("av_track "))
    s_at = next(k for k, l in enumerate(head) if l.startswith("scored_tracks "))
    scored = head[s_at + 1:s_at + 1 + int(head[s_at].split()[1])]
    n_tracks = int(lines[i].split()[1])
    i += 1
    keep = []
    extra = 0
    for _ in range(n_tracks):
        _, tid, otype, cat, k = lines[i].split()
        states = lines[i + 1:i + 1 + int(k)]
        i += 1 + int(k)
        states = [s for s in states if first_step <= int(s.split()[0]) < last_step]
        wanted = tid in (focal, av) or tid in scored
        if not states or not (wanted or extra < others):
            assert not wanted, tid
            continue
        extra += 0 if wanted else 1
        keep.append([f"track {tid} {otype} {cat} {len(states)}"] + states)
    n_lanes = int(lines[i].split()[1])
    i += 1
    lane_blocks = []
    for _ in range(n_lanes):
        p = int(lines[i].split()[4])
        lane_blocks.append(lines[i:i + 1 + p])
        i += 1 + p
    out = head + [f"tracks {len(keep)}"]
    for block in keep:
        out += block
    out.append(f"lanes {lanes}")
    for block in lane_blocks[:lanes]:
        out += block
    return "\n".join(out + ["end", ""])


def tiny_scenario():
    """A hand-made valid scenario: 12 timesteps, a focal track, the AV, one lane."""
    lines = ["sharp-scenario 1", "scenario_id tiny", "city austin", "map_id 1", "num_timesteps 12",
             "num_history 10", "timestep_s 0.1", "start_timestamp_ns 0", "end_timestamp_ns 1100000000",
             "focal_track 7", "av_track AV", "scored_tracks 0", "tracks 2", "track 7 vehicle 3 12"]
    lines += [f"{t} {1.5 * t} 0.25 0 15 0" for t in range(12)]
    lines += ["track AV bus 1 3"] + [f"{t} -10 {t} 1.5707963267948966 0 10" for t in (8, 9, 10)]
    lines += ["lanes 1", "lane 5 VEHICLE 0 20"] + [f"{-20 + 4 * p} 0 0.5" for p in range(20)]
    return "\n".join(lines + ["end", ""])


def scene_seed(steps, per_step):
    """A fuzz_scene.h input: the step count byte, then per step its bytes."""
    data = bytes([steps - 1])
    for s in per_step:
        data += bytes(s)
    return data


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    scenario_path, blob_dir = sys.argv[1], sys.argv[2]
    out = sys.argv[3] if len(sys.argv) > 3 else os.path.join(os.path.dirname(__file__), "..", "data", "fuzz_corpus")

    # scenario_file: a cut of the AV2 scenario, the hand-made one, and a truncated one.
    with open(scenario_path) as f:
        av2 = f.read()
    cut = cut_scenario(av2)
    scenario_file.parse(cut, "cut")
    scenario_file.parse(tiny_scenario(), "tiny")
    write(out, "scenario_file", "av2_cut.scenario", cut)
    write(out, "scenario_file", "tiny.scenario", tiny_scenario())
    write(out, "scenario_file", "truncated.scenario", cut[:len(cut) // 3])

    # blob_loader: header, config entries and the start of the tensor table of real blobs.
    for name, n in (("rt_seed1.bin", 4096), ("rt_ma_seed4.bin", 4096), ("rt_seed1.bin", 200),
                    ("rt_seed1.single.bin", 4096)):
        with open(os.path.join(blob_dir, name), "rb") as f:
            write(out, "blob_loader", f"{name[:-4].replace('.', '_')}_head{n}", f.read(n))
    write(out, "blob_loader", "empty", b"")

    # blob_edits: flags byte, then edits (fuzz_blob_edits.cpp).
    write(out, "blob_edits", "valid_sa", b"\x00")
    write(out, "blob_edits", "valid_ma", b"\x02")
    write(out, "blob_edits", "valid_sa_panels", b"\x04")
    write(out, "blob_edits", "valid_ma_panels", b"\x06")
    write(out, "blob_edits", "panel_width", b"\x04\x01" + struct.pack("<HI", 120, 32))
    write(out, "blob_edits", "tensor_count", b"\x00\x01" + struct.pack("<HI", 28, 3))
    write(out, "blob_edits", "table_dims", b"\x00\x01" + struct.pack("<HI", 128 + 64 * 20 + 88, 9))
    write(out, "blob_edits", "append", b"\x00\x05" + struct.pack("<h", 64))
    write(out, "blob_edits", "no_reseal_flip", b"\x01\x04" + struct.pack("<HB", 300, 0x10))

    # world_step / ma_step: fuzz_scene.h inputs. Per step: 12 - tracks, 24 - lanes,
    # edit count, edits..., target count - 1, target bytes.
    plain = [6, 0, 0, 2, 0, 1, 2]
    write(out, "world_step", "one_step", scene_seed(1, [plain]))
    write(out, "world_step", "stream3", scene_seed(3, [plain, plain, plain]))
    # step 2: the first target jumps by 1e18 m (kind 4, track 0, dx palette 1e18, dy unchanged)
    jump = [6, 0, 1, 4, 0, 0, 22, 6, 0, 2, 0, 1, 2]
    write(out, "world_step", "jump_1e18", scene_seed(3, [plain, jump, plain]))
    # oldest frame of a non-target at FLT_MAX (kind 0: track 3, frame 0, field x, palette FLT_MAX)
    far = [6, 0, 1, 0, 3, 0, 0, 0, 26, 2, 0, 1, 2]
    write(out, "world_step", "far_oldest_frame", scene_seed(2, [plain, far]))
    # a clock glitch (kind 7, palette 1e30) then the true clock
    glitch = [6, 0, 1, 7, 0, 24, 2, 0, 1, 2]
    write(out, "world_step", "clock_glitch", scene_seed(3, [plain, glitch, plain]))
    for name in ("one_step", "stream3", "jump_1e18", "far_oldest_frame", "clock_glitch"):
        with open(os.path.join(out, "world_step", name), "rb") as f:
            write(out, "ma_step", name, f.read())
    print("seeds written to", os.path.normpath(out))


if __name__ == "__main__":
    main()
