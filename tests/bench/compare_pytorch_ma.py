#!/usr/bin/python3
"""Side by side, multi-agent: our PyTorch MA reference and the C++ MA engine on
the same checkpoint and the same inputs, in one run.

    /usr/bin/python3 tests/bench/compare_pytorch_ma.py [--build DIR] [--reps 5] [--steps 3]
        [--threads 1,2] [--json FILE] [--keep DIR]

  1. a random official-format MA checkpoint (sharp-random-checkpoint
     --multi-agent, seed 4) and its blob (sharp-convert);
  2. one scene of 8 rows at full capacity (every row 64 agents / 256 lanes):
     compare_pytorch.py's capacity world, the focal agent plus the 7 moving
     agents nearest to it as rows, each row preprocessed around its own agent
     (tests/python/parity_streams_ma.py's row_sample), `--steps` steps 1 s
     apart, written as MA step directories (bs_indices all 0);
  3. PyTorch: `ma_step` (rows batched in one forward, consistency module,
     memory overwrite) with 1 and 2 torch threads, in a child process with
     compare_pytorch.py's environment (OpenBLAS picks its kernels, glibc
     allocator tuned);
  4. C++: <build>/examples/sharp_tensor_replay --multi-agent --threads T
     --repeat N on the same step directories and blob.
Times: medians over the passes; "first" is step 0 (no memory), "streaming"
the median of the later steps. The machine may be shared: the load is printed.
"""
import argparse
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
PYTHON = "/usr/bin/python3"
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare_pytorch as CP  # noqa: E402

ROWS = 8
STEP_LINE = re.compile(r"^step (\d+): .* time ([0-9.]+) ms", re.M)


def _paths():
    for p in (os.path.join(ROOT, "codegen"), os.path.join(ROOT, "tests", "python")):
        if p not in sys.path:
            sys.path.insert(0, p)


def write_inputs(root, steps):
    """root/in_<i>/ for `steps` steps of one 8-row capacity scene; returns the dirs."""
    import numpy as np
    _paths()
    import parity_streams_ma as PSM
    world = CP.capacity_world(0, steps)
    focal = world.tracks[0]
    f0 = world.start
    moving = [t for t in world.tracks[1:] if t.object_type in (0, 1, 2, 3, 4)]
    moving.sort(key=lambda t: float(np.linalg.norm(t.positions[f0] - focal.positions[f0])))
    dirs = []
    for rows_wanted in (moving,):
        ids = [focal.track_id]
        for t in rows_wanted:
            if len(ids) == ROWS:
                break
            ok = True
            for i in range(steps):
                try:
                    s = PSM.collate([PSM.row_sample(world, t.track_id, f0 + 10 * i)])
                except ValueError:      # unobserved at that frame
                    ok = False
                    break
                if int(s["x_key_valid_mask"].sum()) < 64 or int(s["lane_key_valid_mask"].sum()) < 256:
                    ok = False
                    break
            if ok:
                ids.append(t.track_id)
    if len(ids) < ROWS:
        raise RuntimeError(f"only {len(ids)} rows at capacity")
    for i in range(steps):
        batch = PSM.scene_batch(world, ids, f0 + 10 * i)
        d = os.path.join(root, f"in_{i}")
        os.makedirs(d, exist_ok=True)
        for k, a in PSM.scene_to_numpy(batch).items():
            np.save(os.path.join(d, k + ".npy"), a)
        dirs.append(d)
    return dirs, ids


def torch_worker(args):
    import numpy as np
    import torch
    _paths()
    import parity_streams_ma as PSM
    from sharp_codegen.reference.multi_agent import load_ma_checkpoint, ma_step
    lib = CP.openblas()
    torch.set_num_threads(args.threads)
    if lib is not None:
        lib.openblas_set_num_threads(args.threads)
    ma = load_ma_checkpoint(args.ckpt)
    batches = [PSM.scene_from_numpy({k: np.load(os.path.join(d, k + ".npy")) for k in PSM.MA_BATCH_DTYPES})
               for d in args.data.split(",")]
    times = [[] for _ in batches]
    with torch.no_grad():
        for rep in range(1 + args.reps):
            memories = None
            for i, b in enumerate(batches):
                t0 = time.perf_counter()
                out = ma_step(ma, b, memories)
                memories = out["memories"]
                if rep > 0:
                    times[i].append((time.perf_counter() - t0) * 1e3)
    print(json.dumps({"steps_ms": [statistics.median(t) for t in times], "torch": torch.__version__,
                      "openblas_core": lib.openblas_get_corename().decode() if lib else "n/a"}))


def run_torch(args, threads, dirs):
    cmd = [PYTHON, os.path.abspath(__file__), "--torch-worker", "--threads", str(threads), "--ckpt", args.ckpt_path,
           "--data", ",".join(dirs), "--reps", str(args.reps)]
    r = subprocess.run(cmd, env=CP.torch_env(), capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError("torch worker failed:\n" + r.stderr[-2000:])
    return json.loads(r.stdout.strip().splitlines()[-1])


def run_cpp(args, threads, dirs, out):
    tool = os.path.join(args.build, "examples", "sharp_tensor_replay")
    cmd = [tool, "--multi-agent", "--weights", args.blob_path, "--out", out, "--threads", str(threads),
           "--repeat", str(args.reps + 1)] + dirs
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError("sharp_tensor_replay failed:\n" + r.stdout + r.stderr)
    return {"steps_ms": [float(m.group(2)) for m in STEP_LINE.finditer(r.stdout)]}


def split(steps):
    return steps[0], statistics.median(steps[1:]) if len(steps) > 1 else math.nan


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--json")
    ap.add_argument("--keep")
    ap.add_argument("--torch-worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--ckpt", help=argparse.SUPPRESS)
    ap.add_argument("--data", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.torch_worker:
        args.threads = int(args.threads)
        return torch_worker(args)

    tmp = args.keep or tempfile.mkdtemp(prefix="sharp_cmp_ma_")
    os.makedirs(tmp, exist_ok=True)
    args.ckpt_path, args.blob_path = os.path.join(tmp, "ma_seed4.ckpt"), os.path.join(tmp, "ma_seed4.bin")
    if not os.path.exists(args.blob_path):
        subprocess.run([PYTHON, os.path.join(ROOT, "codegen", "sharp-random-checkpoint"), "--multi-agent", "--seed",
                        "4", args.ckpt_path], check=True, capture_output=True)
        subprocess.run([PYTHON, os.path.join(ROOT, "codegen", "sharp-convert"), "--quiet", args.ckpt_path,
                        args.blob_path], check=True, capture_output=True)
    dirs, ids = write_inputs(os.path.join(tmp, "inputs"), args.steps)
    CP.log(f"scene: {ROWS} rows {ids}, 64 agents / 256 lanes each, {args.steps} steps; {CP.load_str()}")
    rows = []
    for threads in [int(t) for t in args.threads.split(",")]:
        CP.log(f"PyTorch, {threads} thread(s) ... {CP.load_str()}")
        tr = run_torch(args, threads, dirs)
        CP.log(f"C++, {threads} thread(s) ... {CP.load_str()}")
        cr = run_cpp(args, threads, dirs, os.path.join(tmp, f"out_{threads}"))
        tf, ts = split(tr["steps_ms"])
        cf, cs = split(cr["steps_ms"])
        rows.append({"threads": threads, "torch_first_ms": tf, "torch_streaming_ms": ts, "cpp_first_ms": cf,
                     "cpp_streaming_ms": cs, "openblas_core": tr["openblas_core"]})
    print(f"\nMA step, one scene of {ROWS} rows at 64 agents / 256 lanes ({args.steps} steps, median of {args.reps}; "
          f"{CP.load_str()})")
    print(f"{'threads':>7} | {'PyTorch first':>13} {'streaming':>10} | {'C++ first':>10} {'streaming':>10} | "
          f"{'speed-up (streaming)':>20}")
    for r in rows:
        print(f"{r['threads']:>7} | {r['torch_first_ms']:>10.1f} ms {r['torch_streaming_ms']:>7.1f} ms | "
              f"{r['cpp_first_ms']:>7.1f} ms {r['cpp_streaming_ms']:>7.1f} ms | "
              f"{r['torch_streaming_ms'] / r['cpp_streaming_ms']:>19.2f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "scene_rows": ids}, f, indent=1)
    if not args.keep:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
