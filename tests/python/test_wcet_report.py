"""codegen/sharp-wcet-report (sharp_codegen/wcet/): on synthetic sharp_wcet CSVs, the tail fit
(GEV, Gumbel, GPD) recovers a known Gumbel law and gives a pWCET that grows as the probability falls; autocorrelated
steps (AR(1), phi = 0.9) are refused the i.i.d. pWCET and get the block-maxima bound only where long blocks'
maxima pass the tests, regimes lasting hundreds of steps get none; a malformed CSV exits 2 and writes nothing; the
report, its sections and the SVG plots are written, byte-identical run to run.

Run: PYTHONPATH=codegen /usr/bin/python3 -m unittest discover -s tests/python -p test_wcet_report.py -v
Needs Debian's python3-scipy and python3-matplotlib (.ci/install-deps.sh installs them).
"""
import contextlib
import importlib.util
import io
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
TOOL = os.path.join(ROOT, "codegen", "sharp-wcet-report")
ABSENT = [m for m in ("scipy", "matplotlib") if importlib.util.find_spec(m) is None]
MISSING = (f"needs python3-scipy and python3-matplotlib (apt-get install -y python3-scipy "
           f"python3-matplotlib); absent: {', '.join(ABSENT)}") if ABSENT else None

from sharp_codegen.wcet import runs, synthetic  # noqa: E402  (numpy only)

if MISSING is None:
    from sharp_codegen.wcet import analysis, cli, iid, tail

LOC_MS, SCALE_MS = 30.0, 0.5
SECTIONS = ["# Timing evidence report", "## Runs compared", "## Method", "### Set-up", "### Step times",
            "### Blocks", "### Independence and identical distribution", "### Tail fit", "### pWCET", "## Plots"]


def quiet_main(argv):
    """cli.main with its messages captured: (exit status, stderr text)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = cli.main(argv)
    return rc, err.getvalue()


@unittest.skipIf(MISSING, MISSING)
class TailFitRecoversGumbel(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.x = synthetic.step_times(np.random.default_rng(11), 5000, "gumbel", LOC_MS, SCALE_MS, 0.0)

    def test_gev_of_block_maxima_has_the_maxima_law(self):
        # The maximum of b Gumbel(mu, beta) steps is Gumbel(mu + beta ln b, beta): xi = 0.
        fit = tail.fit_gev(self.x)
        self.assertEqual(fit.block, 50)
        self.assertEqual(fit.n_fit, 100)
        self.assertLess(abs(fit.xi), 0.15)
        self.assertAlmostEqual(fit.loc / 1e6, LOC_MS + SCALE_MS * math.log(50), delta=0.15)
        self.assertAlmostEqual(fit.scale / 1e6, SCALE_MS, delta=0.2 * SCALE_MS)
        self.assertGreater(fit.gof_p, 0.05)

    def test_gpd_of_exceedances_is_exponential(self):
        fit = tail.fit_gpd(self.x)
        self.assertEqual(fit.n_fit, 500)
        self.assertLess(abs(fit.xi), 0.2)
        self.assertAlmostEqual(fit.scale / 1e6, SCALE_MS, delta=0.25 * SCALE_MS)

    def test_pwcet_given_monotone_and_near_the_true_quantile(self):
        a = analysis.analyse(runs.Run("g.csv", "", {}, np.arange(len(self.x)), self.x, self.x, self.x, {}))
        self.assertEqual(a.rejected_tests(), [])
        for fit in a.fits.values():
            self.assertTrue(a.gives(fit), a.refusal(fit.method))
            values = [fit.pwcet[p] for p in tail.PROBABILITIES]  # 1e-9, 1e-12, 1e-15
            self.assertEqual(values, sorted(values))
            self.assertGreater(values[0], self.x.max())
        for p in tail.PROBABILITIES:  # Gumbel quantile: mu - beta ln(-ln(1 - p))
            true_ms = LOC_MS - SCALE_MS * math.log(-math.log1p(-p))
            self.assertAlmostEqual(a.gev.pwcet[p] / 1e6, true_ms, delta=0.2 * (true_ms - LOC_MS))  # 9+ decades past the data

    def test_gumbel_fit_has_xi_zero_and_the_true_quantiles(self):
        fit = tail.fit_gev(self.x, xi_zero=True)
        self.assertEqual((fit.method, fit.xi), ("Gumbel", 0.0))
        self.assertAlmostEqual(fit.scale / 1e6, SCALE_MS, delta=0.15 * SCALE_MS)
        for p in tail.PROBABILITIES:
            true_ms = LOC_MS - SCALE_MS * math.log(-math.log1p(-p))
            self.assertAlmostEqual(fit.pwcet[p] / 1e6, true_ms, delta=0.1 * (true_ms - LOC_MS))

    def test_gev_step_exceedance_inverts_the_pwcet(self):
        fit = tail.fit_gev(self.x)
        for p in tail.PROBABILITIES:
            self.assertAlmostEqual(float(fit.step_exceedance(fit.pwcet[p])) / p, 1.0, places=3)

    def test_too_few_steps_give_no_fit(self):
        self.assertIsNone(tail.fit_gev(self.x[:199]))
        self.assertIsNotNone(tail.fit_gev(self.x[:200]))
        self.assertIsNone(tail.fit_gpd(self.x[:150]))


@unittest.skipIf(MISSING, MISSING)
class IidTests(unittest.TestCase):
    @staticmethod
    def analyse(law, n, seed):
        x = synthetic.step_times(np.random.default_rng(seed), n, law, LOC_MS, SCALE_MS, 0.9)
        return analysis.analyse(runs.Run("a.csv", "", {}, np.arange(len(x)), x, x, x, {}))

    def test_ar1_steps_rejected_their_block_maxima_give_a_bound(self):
        # AR(1), phi = 0.9: neighbouring steps alike, maxima of 10 steps nearly independent.
        a = self.analyse("ar1", 1000, 2)
        self.assertEqual([t.name for t in a.rejected_tests()], [t.name for t in a.tests])
        self.assertEqual([(r.b, r.passes(a.alpha)) for r in a.rungs], [(10, True)])
        self.assertIn("peaks over a threshold need independent steps", a.refusal("GPD"))
        gumbel = a.fits["Gumbel"]
        self.assertTrue(a.gives(gumbel), a.refusal("Gumbel"))
        self.assertTrue(gumbel.bound)
        self.assertEqual((gumbel.block, gumbel.n_fit), (10, 100))
        self.assertIn("bound per step from the maxima of blocks of 10 steps", a.basis("Gumbel"))
        # The bound reads P(step > x) off the maxima directly, and lies above the marginal's
        # true quantile: normal(30, 0.5) exceeds 30 + 0.5 * 5.998 ms with probability 1e-9.
        for p in tail.PROBABILITIES:
            self.assertAlmostEqual(float(gumbel.step_exceedance(gumbel.pwcet[p])) / p, 1.0, places=6)
        self.assertGreater(gumbel.pwcet[1e-9] / 1e6, LOC_MS + SCALE_MS * 5.998)

    def test_regimes_refused_at_every_block_size(self):
        # A slow state lasting ~300 steps: no block of at most 50 steps (20 blocks in 1000) hides it.
        a = self.analyse("regimes", 1000, 0)
        self.assertEqual([t.name for t in a.rejected_tests()], [t.name for t in a.tests])
        self.assertEqual([(r.b, r.passes(a.alpha)) for r in a.rungs], [(10, False), (20, False), (50, False)])
        self.assertIsNone(a.block_rung())
        for method in ("GEV", "Gumbel"):
            self.assertIn("and for the block maxima of every block size tried (b = 10, 20, 50)", a.refusal(method))
        self.assertFalse(a.any_given())

    def test_too_few_steps_for_a_longer_block_stop_the_ladder(self):
        a = self.analyse("ar1", 300, 1)
        self.assertEqual([(r.b, r.blocks) for r in a.rungs], [(10, 30)])
        self.assertFalse(a.any_given())

    def test_alternating_series_has_too_many_runs_and_lag1_correlation(self):
        x = np.tile([1.0, 2.0], 100)
        lb, rt = iid.ljung_box(x), iid.runs_test(x)
        self.assertTrue(lb.rejects(0.05))
        self.assertGreater(rt.statistic, 10)  # 200 runs where ~101 are expected
        self.assertTrue(rt.rejects(0.05))

    def test_ljung_box_statistic_by_hand(self):
        x = np.array([1.0, 3.0, 2.0, 5.0, 4.0, 6.0, 8.0, 7.0, 9.0, 10.0])
        d = x - x.mean()
        r1, r2 = (np.dot(d[:-k], d[k:]) / np.dot(d, d) for k in (1, 2))
        self.assertAlmostEqual(iid.ljung_box(x).statistic, 10 * 12 * (r1 * r1 / 9 + r2 * r2 / 8), places=10)

    def test_a_drift_between_halves_is_rejected(self):
        x = np.random.default_rng(4).gumbel(0, 1, 600)
        x[300:] += 1.0
        self.assertTrue(iid.halves_ks(x).rejects(0.05))


@unittest.skipIf(MISSING, MISSING)
class ReportFiles(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="sharp_wcet_")
        cls.iid_csv = synthetic.write([os.path.join(cls.tmp, "warm.csv"), "--samples", "1000", "--targets", "4",
                                       "--seed", "3"])
        cls.ar_csv = synthetic.write([os.path.join(cls.tmp, "ar1.csv"), "--law", "ar1", "--samples", "300",
                                      "--engine", "ma", "--targets", "2", "--mode", "cold"])
        cls.out = os.path.join(cls.tmp, "out")
        cls.proc = subprocess.run([sys.executable, TOOL, cls.iid_csv, cls.ar_csv, "--out", cls.out],
                                  capture_output=True, text=True, timeout=120)
        with open(os.path.join(cls.out, "report.md"), encoding="utf-8") as f:
            cls.report = f.read()

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_exit_0_and_every_section_per_run(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        for s in SECTIONS:
            self.assertIn(s, self.report)
        self.assertEqual(self.report.count("### pWCET"), 2)
        self.assertIn("## Run `warm`: world av2, 4 targets, warm", self.report)
        self.assertIn("## Run `ar1`: ma av2, 2 targets, cold", self.report)
        self.assertIn("SYNTHETIC DATA", self.report)

    def test_pwcet_given_for_iid_and_not_for_ar1(self):
        warm, ar1 = self.report.split("## Run `ar1`")[0].split("## Run `warm`")[1], self.report.split("## Run `ar1`")[1]
        for method in analysis.METHODS:
            self.assertIn(f"- {method}: given (per step, i.i.d. steps).", warm)
        self.assertIn("- GEV: not given: i.i.d. rejected (Ljung-Box p = ", ar1)
        self.assertNotIn(": given (", ar1.split("## Plots")[0])
        self.assertIn("| 10 | 30 |", ar1)  # the block maxima tried

    def test_block_maxima_both_ways(self):
        a = analysis.analyse(runs.read_run(self.iid_csv))
        model = next(b for b in a.blocks if b.name == "kModelStep")
        self.assertEqual(model.occurrences, 4000)
        self.assertGreater(model.max_step, 3.5 * model.max_single)  # 4 targets per step
        self.assertIn("| `kModelStep` | 4000 |", self.report)

    def test_svgs_written_parse_and_carry_no_date(self):
        names = sorted(os.listdir(self.out))
        self.assertIn("step_exceedance.svg", names)
        for block in ("kWorldStep", "kModelStep", "kSceneEncoder", "kConsistencyModule"):
            self.assertIn(f"block_{block}_exceedance.svg", names)
            self.assertIn(f"(block_{block}_exceedance.svg)", self.report)
        for n in names:
            if n.endswith(".svg"):
                with open(os.path.join(self.out, n), encoding="utf-8") as f:
                    text = f.read()
                ET.fromstring(text)
                self.assertNotIn("<dc:date>", text)

    def test_same_inputs_give_the_same_bytes(self):
        again = os.path.join(self.tmp, "again")
        rc, err = quiet_main([self.iid_csv, self.ar_csv, "--out", again])
        self.assertEqual(rc, 0, err)
        for n in os.listdir(self.out):
            with open(os.path.join(self.out, n), "rb") as f1, open(os.path.join(again, n), "rb") as f2:
                self.assertEqual(f1.read(), f2.read(), n)


@unittest.skipIf(MISSING, MISSING)
class MalformedInput(unittest.TestCase):
    GOOD_HEAD = "# tool: sharp_wcet 1\n# engine: world\n" + ",".join(runs.COLUMNS) + "\n"
    STEPS = "0,step,step,-1,-1,0,100,90,,kOk\n1,step,step,-1,-1,0,110,95,,kOk\n"
    CASES = {
        "empty": "",
        "other tool": GOOD_HEAD.replace("sharp_wcet 1", "sharp_wcet 2") + STEPS,
        "no csv header": "# tool: sharp_wcet 1\n" + STEPS,
        "short row": GOOD_HEAD + STEPS + "1,block,kWorldStep,-1,-1,0,100\n",
        "text wall_ns": GOOD_HEAD + STEPS.replace(",110,", ",fast,"),
        "negative wall_ns": GOOD_HEAD + STEPS.replace(",110,", ",-5,"),
        "unknown kind": GOOD_HEAD + STEPS + "1,phase,kWorldStep,-1,-1,0,100,,,\n",
        "bad worker": GOOD_HEAD + STEPS + "1,block,kWorldStep,-1,-1,x,100,,,\n",
        "one step": GOOD_HEAD + STEPS.splitlines()[0] + "\n",
        "repeated sample": GOOD_HEAD + STEPS + STEPS.splitlines()[0] + "\n",
        "bad header line": "# tool: sharp_wcet 1\n# no colon here\n" + ",".join(runs.COLUMNS) + "\n" + STEPS,
    }

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="sharp_wcet_bad_")
        self.addCleanup(shutil.rmtree, self.tmp, True)

    def test_each_defect_exits_2_and_writes_nothing(self):
        good = os.path.join(self.tmp, "good.csv")
        with open(good, "w") as f:
            f.write(self.GOOD_HEAD + self.STEPS)
        for name, text in self.CASES.items():
            with self.subTest(name):
                path = os.path.join(self.tmp, "bad.csv")
                with open(path, "w") as f:
                    f.write(text)
                out = os.path.join(self.tmp, "out")
                rc, err = quiet_main([good, path, "--out", out])
                self.assertEqual(rc, 2, name)
                self.assertIn("bad.csv: not a sharp_wcet CSV", err)
                self.assertFalse(os.path.exists(out))

    def test_missing_file_exits_2_from_the_launcher(self):
        r = subprocess.run([sys.executable, TOOL, os.path.join(self.tmp, "absent.csv"), "--out",
                            os.path.join(self.tmp, "out")], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 2)
        self.assertIn("absent.csv", r.stderr)


if __name__ == "__main__":
    unittest.main()
