#!/usr/bin/python3
"""Side by side: the PyTorch reference and the C++ engine on the same
checkpoint and the same inputs, in one run.

    /usr/bin/python3 tests/bench/compare_pytorch.py [--build DIR] [--reps 10] [--steps 3]
        [--batches 1,16] [--threads 1,2] [--json FILE] [--keep DIR]

What it does:
  1. a random official-format checkpoint (codegen/sharp-random-checkpoint,
     seed 1, biased) and its blob (codegen/sharp-convert): the same weights
     for both sides;
  2. official-format step directories (.npy per batch key) for B = 1 and
     B = 16 targets at full capacity (64 agents, 256 lanes in every row and
     step): `--steps` steps 1 s apart per target, made with the generator of
     tests/python/parity_streams.py (worlds with enough agents and lanes that
     every row is cut to the capacity);
  3. PyTorch reference (codegen/sharp_codegen/reference: eval, no_grad, the
     whole batch in one forward per step, memory fed back) with 1 and 2 torch
     threads (OpenBLAS threads set to the same number), in a child process
     whose environment has OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE removed (so
     OpenBLAS picks its own AVX-512 kernels; the kernel in use is read back
     with openblas_get_corename) and glibc's allocator tuned for large
     tensors (MALLOC_ARENA_MAX, MALLOC_MMAP_THRESHOLD_, MALLOC_TRIM_THRESHOLD_,
     MALLOC_TOP_PAD_);
  4. the C++ engine through <build>/tests/bench/sharp_time_steps (same .npy
     directories, same checkpoint as a blob) with 1 and 2 threads ("n/a"
     where the engine or the tool has no thread support);
  5. single-thread sgemm peak of the machine (torch.mm 2048^3 on 1 thread
     with OpenBLAS's AVX-512 kernel, best of 20; the median is printed too)
     and the engine's share of it.

Every time is the median of >= --reps runs of the whole stream (reset, then
the steps in order); the first step (no memory) and the streaming steps (all
later steps pooled) are reported apart. Machine load (os.getloadavg) is
printed with each phase: the machine may be shared.
"""
import argparse
import ctypes
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
PYTHON = "/usr/bin/python3"


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def load_str():
    a, b, c = os.getloadavg()
    return f"load {a:.2f} {b:.2f} {c:.2f} on {os.cpu_count()} cpus"


# ---------------------------------------------------------------- inputs
def _parity_streams():
    """tests/python/parity_streams.py (it imports sharp_codegen from codegen/)."""
    for p in (os.path.join(ROOT, "codegen"), os.path.join(ROOT, "tests", "python")):
        if p not in sys.path:
            sys.path.insert(0, p)
    import parity_streams
    return parity_streams


def capacity_world(seed, steps):
    """A world whose every step has >= 63 other agents and >= 256 lanes in range."""
    import numpy as np
    PS = _parity_streams()
    rng = np.random.default_rng(1000 + seed)
    start = 10
    frames = start + 10 * (steps - 1) + 1
    o = np.array([4821.37, -1936.52]) + rng.uniform(-2000, 2000, 2)
    h0 = float(rng.uniform(-math.pi, math.pi))
    focal = PS._track(301, 0, 3, o, h0, 9.0, 0.03, frames, np.ones(frames, bool))
    others = []
    for i in range(150):
        anchor = int(rng.integers(0, frames))
        p0 = focal.positions[anchor] + rng.uniform(-95.0, 95.0, 2)
        otype = int((0, 1, 2, 3, 4, 5, 8)[i % 7])
        speed = 0.0 if otype in (5, 8) else float(rng.uniform(0.5, 12.0))
        others.append(PS._track(5000 + i, otype, int(rng.integers(0, 3)), p0, float(rng.uniform(-math.pi, math.pi)),
                                speed, float(rng.normal(0.0, 0.05)), frames, np.ones(frames, bool)))
    lanes = PS._straight_lanes(o + [-60.0, -40.0], h0, 18, 8.0, 16, 22.0, -140.0)
    lanes += PS._straight_lanes(o + [40.0, 20.0], h0 + math.pi / 2, 12, 12.0, 14, 24.0, -160.0)
    return PS.World([focal] + others, np.stack(lanes).astype(np.float32), start)


def write_inputs(root, batch, steps):
    """root/in_<i>/<key>.npy for `steps` steps of `batch` capacity rows; returns the dirs."""
    PS = _parity_streams()
    worlds = [capacity_world(s, steps) for s in range(batch)]
    batches = [PS.collate([PS.process_row(w, w.start + 10 * i) for w in worlds]) for i in range(steps)]
    for b in batches:
        na = b["x_key_valid_mask"].sum(1)
        nl = b["lane_key_valid_mask"].sum(1)
        if int(na.min()) != 64 or int(nl.min()) != 256:
            raise RuntimeError(f"capacity world below capacity: agents {na.tolist()} lanes {nl.tolist()}")
    return PS.write_stream(batches, root)


# ---------------------------------------------------------------- PyTorch worker (child process)
def openblas():
    for name in ("libopenblas.so.0", "libopenblas.so"):
        try:
            lib = ctypes.CDLL(name)
            lib.openblas_get_corename.restype = ctypes.c_char_p
            lib.openblas_get_config.restype = ctypes.c_char_p
            return lib
        except OSError:
            continue
    return None


def machine_busy_seconds():
    """Busy CPU seconds of the whole machine (/proc/stat user+nice+system+irq+softirq+steal)."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:9]]
        return (v[0] + v[1] + v[2] + v[5] + v[6] + v[7]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


def torch_worker(args):
    import numpy as np
    import torch
    sys.path.insert(0, os.path.join(ROOT, "codegen"))
    from sharp_codegen.reference import BATCH_KEYS, load_reference_checkpoint
    lib = openblas()
    torch.set_num_threads(args.threads)
    if lib is not None:
        lib.openblas_set_num_threads(args.threads)
    info = {
        "torch": torch.__version__, "torch_threads": torch.get_num_threads(),
        "openblas_core": lib.openblas_get_corename().decode() if lib else "n/a",
        "openblas_config": lib.openblas_get_config().decode() if lib else "n/a",
        "openblas_threads": lib.openblas_get_num_threads() if lib else None,
        "env": {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "MALLOC_ARENA_MAX",
                                               "MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_",
                                               "MALLOC_TOP_PAD_", "OMP_NUM_THREADS", "OMP_WAIT_POLICY")},
    }
    result = {"info": info}
    if args.sgemm:
        n = 2048
        a, b = torch.randn(n, n), torch.randn(n, n)
        for _ in range(3):
            torch.mm(a, b)
        ts = []
        for _ in range(20):
            t0 = time.perf_counter()
            torch.mm(a, b)
            ts.append(time.perf_counter() - t0)
        result["sgemm"] = {"n": n, "median_s": statistics.median(ts), "min_s": min(ts),
                           "gflops_median": 2 * n ** 3 / statistics.median(ts) / 1e9,
                           "gflops_best": 2 * n ** 3 / min(ts) / 1e9}
    if args.data:
        model = load_reference_checkpoint(args.ckpt)
        model.eval()
        dirs = args.data.split(",")
        batches = []
        for d in dirs:
            batches.append({k: torch.from_numpy(np.load(os.path.join(d, k + ".npy"))) for k in BATCH_KEYS})
        times = [[] for _ in dirs]
        busy0, own0, wall0 = machine_busy_seconds(), time.process_time(), time.perf_counter()
        with torch.no_grad():
            for rep in range(args.warmup + args.reps):
                memory = None
                for i, batch in enumerate(batches):
                    t0 = time.perf_counter()
                    out = model(batch, memory)
                    memory = out["memory"]
                    dt = time.perf_counter() - t0
                    if rep >= args.warmup:
                        times[i].append(dt * 1e3)
        wall = time.perf_counter() - wall0
        other = max(0.0, (machine_busy_seconds() - busy0) - (time.process_time() - own0)) / wall
        result["other_processes_cpus"] = round(other, 2)
        result["steps"] = [{"dir": d, "wall_ms": t, "median_ms": statistics.median(t)} for d, t in zip(dirs, times)]
        result["batch"] = int(batches[0]["theta"].shape[0])
    print(json.dumps(result))


def torch_env():
    env = dict(os.environ)
    for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
              "GOTO_NUM_THREADS"):
        env.pop(k, None)
    env.update({
        "MALLOC_ARENA_MAX": "2",                  # few arenas: large blocks stay reusable
        "MALLOC_MMAP_THRESHOLD_": "33554432",     # 32 MiB (glibc's maximum): activations come from the heap
        "MALLOC_TRIM_THRESHOLD_": "1073741824",   # never give the heap back between steps
        "MALLOC_TOP_PAD_": "268435456",           # grow the heap in 256 MiB steps
        # Idle OpenMP threads sleep instead of spinning: with 2 threads on 2 cores the
        # spinning OpenMP pool and OpenBLAS's own threads otherwise fight for the cores.
        "OMP_WAIT_POLICY": "PASSIVE",
        "PYTHONPATH": os.path.join(ROOT, "codegen"),
    })
    return env


def run_torch(args, threads, dirs=None, sgemm=False):
    cmd = [PYTHON, os.path.abspath(__file__), "--torch-worker", "--threads", str(threads), "--reps", str(args.reps),
           "--warmup", "1", "--ckpt", args.ckpt_path]
    if dirs:
        cmd += ["--data", ",".join(dirs)]
    if sgemm:
        cmd += ["--sgemm"]
    r = subprocess.run(cmd, env=torch_env(), capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError("torch worker failed:\n" + r.stderr[-4000:])
    return json.loads(r.stdout.strip().splitlines()[-1])


def run_cpp(args, threads, dirs):
    tool = os.path.join(args.build, "tests", "bench", "sharp_time_steps")
    if not os.path.exists(tool):
        return {"supported": False, "why": f"{tool} not built"}
    cmd = [tool, "steps", "--weights", args.blob_path, "--reps", str(args.reps), "--threads", str(threads)] + dirs
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        return {"supported": False, "why": "sharp_time_steps failed: " + r.stderr.strip()[-500:]}
    try:
        return json.loads(r.stdout)
    except ValueError:
        return {"supported": False, "why": "unparsable output: " + r.stdout[:200]}


# ---------------------------------------------------------------- summary
def split_first_streaming(steps, key="wall_ms"):
    """(median first-step ms, median streaming-step ms over all later steps and reps)."""
    first = statistics.median(steps[0][key])
    later = [t for s in steps[1:] for t in s[key]]
    return first, (statistics.median(later) if later else float("nan"))


def fmt(x, w=9, p=1):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a".rjust(w)
    return f"{x:{w}.{p}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=os.environ.get("SHARP_BUILD_DIR", os.path.join(ROOT, "build")),
                    help="build tree with tests/bench/sharp_time_steps")
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--steps", type=int, default=3, help="steps per stream (1 first + streaming ones)")
    ap.add_argument("--batches", default="1,16")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--json", help="write all results here")
    ap.add_argument("--keep", help="keep checkpoint and inputs in this directory")
    # child-process mode
    ap.add_argument("--torch-worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--ckpt", help=argparse.SUPPRESS)
    ap.add_argument("--data", help=argparse.SUPPRESS)
    ap.add_argument("--sgemm", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--warmup", type=int, default=1, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.torch_worker:
        args.threads = int(args.threads)
        return torch_worker(args)
    if args.reps < 10:
        log("note: --reps below 10: medians are less robust than the issue asks")
    batches = [int(x) for x in args.batches.split(",")]
    threads = [int(x) for x in args.threads.split(",")]
    work = args.keep or tempfile.mkdtemp(prefix="sharp_compare_")
    os.makedirs(work, exist_ok=True)
    try:
        args.ckpt_path = os.path.join(work, "seed1.ckpt")
        args.blob_path = os.path.join(work, "seed1.bin")
        if not os.path.exists(args.blob_path):
            subprocess.run([PYTHON, os.path.join(ROOT, "codegen", "sharp-random-checkpoint"), "--seed", "1",
                            args.ckpt_path], check=True, capture_output=True)
            subprocess.run([PYTHON, os.path.join(ROOT, "codegen", "sharp-convert"), "--quiet", args.ckpt_path,
                            args.blob_path], check=True, capture_output=True)
        dirs = {}
        for B in batches:
            root = os.path.join(work, f"b{B}")
            if os.path.exists(os.path.join(root, f"in_{args.steps - 1}", "timestamp.npy")):
                dirs[B] = [os.path.join(root, f"in_{i}") for i in range(args.steps)]
            else:
                dirs[B] = write_inputs(root, B, args.steps)
        log(f"inputs: {work} (B = {batches}, {args.steps} steps, 64 agents / 256 lanes per row); {load_str()}")

        results = {"load_start": os.getloadavg(), "reps": args.reps, "steps": args.steps, "torch": {}, "cpp": {}}
        log("sgemm peak (torch.mm 2048, 1 thread) ...")
        peak = run_torch(args, 1, sgemm=True)
        results["sgemm"] = peak["sgemm"]
        results["torch_info"] = peak["info"]
        log(f"  {peak['sgemm']['gflops_best']:.1f} GFLOP/s best, {peak['sgemm']['gflops_median']:.1f} median "
            f"({peak['info']['openblas_core']}); {load_str()}")
        for B in batches:
            for T in threads:
                log(f"PyTorch reference B={B} threads={T} ...")
                r = run_torch(args, T, dirs[B])
                results["torch"][f"{B}/{T}"] = r
                log(f"  {load_str()}; other processes {r.get('other_processes_cpus', 'n/a')} cpus during the run")
                log(f"C++ engine B={B} threads={T} ...")
                c = run_cpp(args, T, dirs[B])
                results["cpp"][f"{B}/{T}"] = c
                log(f"  {load_str()}; other processes {c.get('other_processes_cpus', 'n/a')} cpus during the run")
        results["load_end"] = os.getloadavg()

        # ---- table
        info = results["torch_info"]
        lines = []
        lines.append(f"PyTorch {info['torch']}, OpenBLAS core {info['openblas_core']}; "
                     f"C++ {next((c.get('isa') for c in results['cpp'].values() if c.get('supported')), 'n/a')}; "
                     f"median of {args.reps} runs; wall ms per step for all B targets")
        hdr = f"{'B':>3} {'step':<10}" + "".join(f"{'torch ' + str(t) + 't':>11}" for t in threads) + \
              "".join(f"{'C++ ' + str(t) + 't':>11}" for t in threads) + \
              "".join(f"{'ratio ' + str(t) + 't':>11}" for t in threads) + f"{'C++ GFLOP/s':>13}{'peak %':>8}" + \
              f"{'torch GFLOP/s':>15}"
        lines.append(hdr)
        # The peak is the best of 20 (a property of the machine: slower runs were disturbed).
        peak_gf = results["sgemm"]["gflops_best"]
        summary = []
        for B in batches:
            for idx, kind in ((0, "first"), (1, "streaming")):
                tv, cv = [], []
                for T in threads:
                    tr = results["torch"][f"{B}/{T}"]
                    tv.append(split_first_streaming(tr["steps"])[idx])
                    cr = results["cpp"][f"{B}/{T}"]
                    cv.append(split_first_streaming(cr["steps"])[idx] if cr.get("supported") else None)
                ratios = [(t / c if c else None) for t, c in zip(tv, cv)]
                gf = share = tgf = None
                c1 = results["cpp"].get(f"{B}/1", {})
                if c1.get("supported") and 1 in threads:
                    st = [c1["steps"][0]] if idx == 0 else c1["steps"][1:]
                    flops = statistics.mean(x["flops"]["total"] for x in st)
                    ref_flops = statistics.mean(x["reference_flops"] for x in st)
                    c_ms, t_ms = cv[threads.index(1)], tv[threads.index(1)]
                    gf = flops / (c_ms * 1e6) if c_ms else None
                    share = 100.0 * gf / peak_gf if gf else None
                    tgf = ref_flops / (t_ms * 1e6) if t_ms else None
                lines.append(f"{B:>3} {kind:<10}" + "".join(fmt(x, 11) for x in tv) + "".join(fmt(x, 11) for x in cv)
                             + "".join(fmt(x, 11, 2) for x in ratios) + fmt(gf, 13) + fmt(share, 8) + fmt(tgf, 15))
                summary.append({"B": B, "step": kind, "torch_gflops_1t_own_flops": tgf, "torch_ms": dict(zip(threads, tv)),
                                "cpp_ms": dict(zip(threads, cv)), "ratio_torch_over_cpp": dict(zip(threads, ratios)),
                                "cpp_gflops_1t": gf, "cpp_share_of_sgemm_peak_pct": share})
        lines.append(f"machine sgemm peak, 1 thread: {peak_gf:.1f} GFLOP/s best of 20 "
                     f"({results['sgemm']['gflops_median']:.1f} median; torch.mm {results['sgemm']['n']}^3, "
                     f"OpenBLAS {info['openblas_core']})")
        lines.append("C++ GFLOP/s: analytic GEMM FLOPs of the step (tests/bench/flop_model.h) / C++ 1-thread median; "
                     "peak % = that / the sgemm peak (an FMA kernel; the engine's portable build has no FMA).")
        lines.append("torch GFLOP/s: the reference's own GEMM FLOPs (dense masked target sets, full second lane conv, "
                     "streamer twice: more than the engine's) / torch 1-thread median. "
                     "ratio = PyTorch / C++ at the same thread count.")
        lines.append(f"load: start {results['load_start'][0]:.2f}, end {results['load_end'][0]:.2f} "
                     f"(1-min averages, {os.cpu_count()} cpus); other processes during each run (cpus): " +
                     ", ".join(f"torch {k}: {v.get('other_processes_cpus', 'n/a')}" for k, v in results["torch"].items())
                     + "; " + ", ".join(f"C++ {k}: {v.get('other_processes_cpus', 'n/a')}"
                                        for k, v in results["cpp"].items()) + "  (B/threads)")
        for B in batches:
            for T in threads:
                c = results["cpp"][f"{B}/{T}"]
                if not c.get("supported"):
                    lines.append(f"C++ B={B} threads={T}: n/a ({c.get('why', '')})")
        results["summary"] = summary
        print("\n".join(lines))
        if args.json:
            with open(args.json, "w") as f:
                json.dump(results, f, indent=1)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
