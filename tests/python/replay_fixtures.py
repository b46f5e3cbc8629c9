"""Shared by the sharp_replay tests (test_replay.py, test_replay_parity.py,
test_replay_capacity.py, ...): paths, the real AV2 test scenario, its import,
the seed-1 fixture and its golden replay hash."""
import fcntl
import os
import subprocess
import sys
import tempfile

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.environ.get("SHARP_BUILD_DIR", os.path.join(ROOT, "build"))
REPLAY = os.path.join(BUILD, "examples", "sharp_replay")
IMPORTER = os.path.join(ROOT, "codegen", "av2-import", "av2-import")
SCENARIO_DIR = os.path.join(ROOT, "tests", "data", "av2", "0a1e6f0a-1817-4a98-b02e-db8c9327d151")
FOCAL, SCORED = 138951, 139344          # the scenario's focal and scored tracks
GOLDEN_HASH = os.path.join(ROOT, "tests", "data", "replay_golden", "rt_seed1.hash")   # sharp_replay of the seed-1 blob


def import_scenario(out):
    """codegen/av2-import of the test scenario. Serialised with a lock file: on first use the
    wrapper runs `npm ci`, which two tests running in parallel must not do at the same time."""
    with open(os.path.join(tempfile.gettempdir(), "sharp_av2_import.lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        r = subprocess.run([IMPORTER, SCENARIO_DIR, out], capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise AssertionError(f"av2-import failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")


def fixture_checkpoint(tmp):
    """(ckpt, blob) of seed 1 (biased): the ctest fixture's ($SHARP_TESTDATA), else made in tmp."""
    d = os.environ.get("SHARP_TESTDATA")
    if d and all(os.path.exists(os.path.join(d, "rt_seed1" + e)) for e in (".ckpt", ".bin")):
        return os.path.join(d, "rt_seed1.ckpt"), os.path.join(d, "rt_seed1.bin")
    ckpt, blob = os.path.join(tmp, "rt_seed1.ckpt"), os.path.join(tmp, "rt_seed1.bin")
    subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-random-checkpoint"), "--seed", "1", ckpt],
                   check=True, capture_output=True)
    subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-convert"), ckpt, blob, "--quiet"],
                   check=True, capture_output=True)
    return ckpt, blob


def replay_workspace(prefix):
    """(tmp, ckpt, blob, scenario) for a replay test class: a new temporary directory (the class removes
    it), the seed-1 fixture (fixture_checkpoint) and the test scenario imported into tmp/av2.scenario."""
    tmp = tempfile.mkdtemp(prefix=prefix)
    ckpt, blob = fixture_checkpoint(tmp)
    scenario = os.path.join(tmp, "av2.scenario")
    import_scenario(scenario)
    return tmp, ckpt, blob, scenario
