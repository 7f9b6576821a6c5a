"""The statistics of tests/bench/results.py (`compare`) against closed
forms and hand-worked examples. Standard library only:

    python3 tests/bench/results_test.py
"""
import contextlib
import io
import itertools
import math
import os
import random
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import results  # noqa: E402


def brute_force_p(a, b):
    """Two-sided exact Mann–Whitney p by listing every split, with U
    counted pair by pair (ties ½): independent of results.py's ranks."""
    def u(x, y):
        return sum(1.0 if p > q else 0.5 if p == q else 0.0
                   for p in x for q in y)
    pooled, n_a = a + b, len(a)
    centre = n_a * len(b) / 2
    observed = abs(u(a, b) - centre)
    splits = extreme = 0
    for chosen in itertools.combinations(range(len(pooled)), n_a):
        rest = [pooled[i] for i in range(len(pooled)) if i not in chosen]
        splits += 1
        extreme += abs(u([pooled[i] for i in chosen], rest) - centre) \
            >= observed - 1e-12
    return extreme / splits


class MannWhitneyExact(unittest.TestCase):
    def test_separated_five_and_five(self):
        # Only the observed split and its mirror are as extreme:
        # 2 / C(10, 5) = 2 / 252, the smallest p at 5 + 5 seeds.
        a, b = [11.0, 12.5, 13.0, 14.0, 15.0], [1.0, 2.0, 3.0, 4.0, 5.0]
        self.assertEqual(results.mann_whitney_exact(a, b), (25.0, 2 / 252))
        self.assertEqual(results.mann_whitney_exact(b, a), (0.0, 2 / 252))

    def test_separated_three_and_three(self):
        self.assertEqual(results.mann_whitney_exact([4, 5, 6], [1, 2, 3]),
                         (9.0, 2 / 20))

    def test_separated_ten_and_ten(self):
        a, b = list(range(10, 20)), list(range(10))
        self.assertEqual(results.mann_whitney_exact(a, b)[1], 2 / 184756)

    def test_hand_example(self):
        # a = {1, 2, 4}, b = {3, 5, 6}: U = 1 (only 4 > 3). U over the 20
        # splits of 3 + 3 has counts 1, 1, 2, 3, 3, 3, 3, 2, 1, 1 for
        # U = 0..9; |U − 4.5| ≥ 3.5 for U in {0, 1, 8, 9}: p = 4 / 20.
        self.assertEqual(results.mann_whitney_exact([1, 2, 4], [3, 5, 6]),
                         (1.0, 4 / 20))

    def test_hand_example_with_a_tie(self):
        # Pooled 1, 2, 3, 3, 4, 5: mid-ranks 1, 2, 3.5, 3.5, 5, 6. a's rank
        # sum 6.5, U = 0.5. Rank sums at least 4 from the mean 10.5: 6.5
        # ({1, 2, 3.5}, either 3.5) and 14.5 ({3.5, 5, 6}): p = 4 / 20.
        self.assertEqual(results.mann_whitney_exact([1, 2, 3], [3, 4, 5]),
                         (0.5, 4 / 20))

    def test_identical_samples(self):
        self.assertEqual(results.mann_whitney_exact([1, 2, 3], [1, 2, 3]),
                         (4.5, 1.0))

    def test_equals_listing_every_split(self):
        rng = random.Random(34)
        for n_a, n_b in ((5, 5), (3, 3), (4, 6), (2, 7), (6, 4)):
            for _ in range(5):
                # Few distinct values, so that ties are common.
                a = [rng.randint(0, 6) for _ in range(n_a)]
                b = [rng.randint(0, 6) for _ in range(n_b)]
                self.assertAlmostEqual(results.mann_whitney_exact(a, b)[1],
                                       brute_force_p(a, b), places=12,
                                       msg=f"{a} {b}")
                a = [rng.gauss(0, 1) for _ in range(n_a)]
                b = [rng.gauss(0.5, 1) for _ in range(n_b)]
                self.assertAlmostEqual(results.mann_whitney_exact(a, b)[1],
                                       brute_force_p(a, b), places=12)


class Welch(unittest.TestCase):
    def test_equal_variances_and_sizes(self):
        # s² = 2.5 each: SE = sqrt(2.5/5 + 2.5/5) = 1, df = 2n − 2 = 8.
        diff, se, df = results.welch([11, 12, 13, 14, 15], [1, 2, 3, 4, 5])
        self.assertEqual(diff, 10.0)
        self.assertAlmostEqual(se, 1.0, places=14)
        self.assertAlmostEqual(df, 8.0, places=12)
        for n in (3, 10):
            a = [float(i) for i in range(n)]
            self.assertAlmostEqual(
                results.welch(a, [x + 7 for x in a])[2], 2 * n - 2,
                places=12)

    def test_hand_example(self):
        # a = {0, 2}: s² = 2, s²/n = 1; b = {1, 2, 3}: s² = 1, s²/n = 1/3.
        # df = (4/3)² / (1²/1 + (1/3)²/2) = (16/9) / (19/18) = 32/19.
        diff, se, df = results.welch([0, 2], [1, 2, 3])
        self.assertEqual(diff, -1.0)
        self.assertAlmostEqual(se, math.sqrt(4 / 3), places=14)
        self.assertAlmostEqual(df, 32 / 19, places=12)

    def test_one_sample_without_spread(self):
        # All the variance is b's: df = n_b − 1.
        self.assertAlmostEqual(results.welch([3, 3, 3], [1, 2, 3, 4])[2],
                               3.0, places=12)

    def test_too_few_values(self):
        diff, se, df = results.welch([1.0], [1.0, 2.0])
        self.assertEqual(diff, -0.5)
        self.assertTrue(se != se and df != df)


class StudentT(unittest.TestCase):
    def test_cdf_closed_forms(self):
        for t in (-5.0, -1.3, -0.2, 0.0, 0.7, 2.0, 9.0):
            # df = 1 is Cauchy; df = 2: F(t) = ½ + t / (2 sqrt(2 + t²)).
            self.assertAlmostEqual(results.t_cdf(t, 1),
                                   0.5 + math.atan(t) / math.pi, places=12)
            self.assertAlmostEqual(results.t_cdf(t, 2),
                                   0.5 + t / (2 * math.sqrt(2 + t * t)),
                                   places=12)

    def test_quantiles(self):
        for q in (0.6, 0.9, 0.975, 0.995):
            self.assertAlmostEqual(results.t_quantile(q, 1),
                                   math.tan(math.pi * (q - 0.5)), places=9)
            self.assertAlmostEqual(results.t_quantile(q, 2),
                                   (2 * q - 1) / math.sqrt(2 * q * (1 - q)),
                                   places=9)
        # Printed tables: t₀.₉₇₅ at 4, 8 and 30 df; the normal's 1.95996.
        self.assertAlmostEqual(results.t_quantile(0.975, 4), 2.776445,
                               places=6)
        self.assertAlmostEqual(results.t_quantile(0.975, 8), 2.306004,
                               places=6)
        self.assertAlmostEqual(results.t_quantile(0.975, 30), 2.042272,
                               places=6)
        self.assertAlmostEqual(results.t_quantile(0.975, 1e7), 1.959964,
                               places=5)
        self.assertAlmostEqual(results.t_quantile(0.025, 8), -2.306004,
                               places=6)


class Compare(unittest.TestCase):
    def test_a_results_folder(self):
        with tempfile.TemporaryDirectory() as root:
            # PPO's seeds return 1..5 at every evaluation; the config's
            # 11..15 in the first 17, then 21..25 in the last 3: ΔAUC =
            # 10 + 3·10/20 = 11.5 and Δfinal = 20, each with SE 1 and df 8.
            for config, early, late in (("ppo", 0, 0), ("ppo-sts", 10, 20)):
                for seed in range(5):
                    run = os.path.join(root, "hopper", config, f"seed{seed}")
                    os.makedirs(run)
                    with open(os.path.join(run, "eval.csv"), "w") as f:
                        f.write("iteration,env_steps,eval_return_mean\n")
                        for i in range(20):
                            value = seed + 1 + (early if i < 17 else late)
                            f.write(f"{i},{(i + 1) * 50000},{value}\n")
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                results.main(["results.py", "compare", root])
            lines = out.getvalue().splitlines()
        self.assertEqual(len(lines), 3)
        self.assertEqual(
            lines[2], "| hopper | ppo-sts | 5 | 5 | +11.50 ± 1.00 | 8.0 "
            "| 2.31 | 0.0079 | +20.00 ± 1.00 | 8.0 | 2.31 | 0.0079 |")


class Selection(unittest.TestCase):
    """`compare` and `samples` on chosen pairs and seeds."""
    def write(self, root, config, seed, values):
        run = os.path.join(root, "hopper", config, f"seed{seed}")
        os.makedirs(run)
        with open(os.path.join(run, "eval.csv"), "w") as f:
            f.write("iteration,env_steps,eval_return_mean\n")
            for i, value in enumerate(values):
                f.write(f"{i},{(i + 1) * 5000},{value}\n")

    def run_main(self, *args):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            results.main(["results.py", *args])
        return out.getvalue().splitlines()

    def folder(self, root):
        # Seeds 10-14: `tuned` is `base` + 10 at every evaluation. Seeds
        # 0-4, which --seeds 10-14 must leave out: `tuned` is 1000 below.
        for seed in range(5):
            self.write(root, "base", 10 + seed, [seed + 1] * 4)
            self.write(root, "tuned", 10 + seed, [seed + 11] * 4)
            self.write(root, "base", seed, [seed + 1] * 4)
            self.write(root, "tuned", seed, [seed - 999] * 4)
        # No `ppo` config, so the default comparisons would print none.

    def test_compare_a_pair_on_held_out_seeds(self):
        with tempfile.TemporaryDirectory() as root:
            self.folder(root)
            lines = self.run_main("compare", root, "--seeds", "10-14",
                                  "hopper:tuned:base")
        self.assertEqual(lines[2], "| hopper | tuned | base | 5 | 5 "
                         "| +10.00 ± 1.00 | 8.0 | 2.31 | 0.0079 "
                         "| +10.00 ± 1.00 | 8.0 | 2.31 | 0.0079 |")
        self.assertEqual(len(lines), 3)

    def test_samples_against_a_named_baseline(self):
        with tempfile.TemporaryDirectory() as root:
            # Seed 10 of `late` reaches base's final return (1) only at
            # its third evaluation, 15 000 steps: 3x base's 5 000.
            self.folder(root)
            self.write(root, "late", 10, [0, 0, 3, 3])
            lines = self.run_main("samples", root, "--seeds", "10-10",
                                  "hopper:late:base", "hopper:tuned:base")
        self.assertEqual(lines[2:], [
            "| hopper | base | base | 1 | 1.00 | 5000 | 1.00 |",
            "| hopper | late | base | 1 | 1.00 | 15000 | 3.00 |",
            "| hopper | tuned | base | 1 | 1.00 | 5000 | 1.00 |"])

    def test_table_keeps_the_chosen_seeds(self):
        with tempfile.TemporaryDirectory() as root:
            self.folder(root)
            for config in ("base", "tuned"):
                for seed in list(range(5)) + list(range(10, 15)):
                    path = os.path.join(root, "hopper", config, f"seed{seed}",
                                        "metrics.csv")
                    with open(path, "w") as f:
                        f.write("iteration,env_steps,wall_s\n0,5000,1\n")
            lines = self.run_main("table", root, "--seeds", "10-14")
        self.assertEqual([line.split(" | ")[1:4] for line in lines[2:]], [
            ["base", "10, 11, 12, 13, 14", "3.00 ± 1.58"],
            ["tuned", "10, 11, 12, 13, 14", "13.0 ± 1.6"]])

    def test_a_pair_without_runs_is_an_error(self):
        with tempfile.TemporaryDirectory() as root:
            self.folder(root)
            with self.assertRaises(SystemExit) as stop:
                self.run_main("compare", root, "hopper:tuned:ppo")
        self.assertIn("no runs of hopper/ppo", str(stop.exception))


class Metric(unittest.TestCase):
    def test_median_min_max_per_seed(self):
        with tempfile.TemporaryDirectory() as root:
            run = os.path.join(root, "walker2d", "ppo-sts-kl", "seed3")
            os.makedirs(run)
            with open(os.path.join(run, "metrics.csv"), "w") as f:
                f.write("iteration,env_steps,ell_over_p\n")
                # An empty value (no target yet) is left out.
                for i, v in enumerate(["", "2", "1", "900", "3"]):
                    f.write(f"{i},{i * 5000},{v}\n")
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                results.main(["results.py", "metric", root,
                              "walker2d/ppo-sts-kl", "ell_over_p"])
        self.assertEqual(out.getvalue().splitlines()[2],
                         "| 3 | 4 | 2.5 | 1 | 900 | 3 | 906 |")


class Grid(unittest.TestCase):
    def write(self, root, task, config, seed, value):
        run = os.path.join(root, task, config, f"seed{seed}")
        os.makedirs(run)
        with open(os.path.join(run, "eval.csv"), "w") as f:
            f.write("iteration,env_steps,eval_return_mean\n")
            for i in range(4):
                f.write(f"{i},{(i + 1) * 50000},{value}\n")

    def best(self, root):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            results.main(["results.py", "grid", root, "--best"])
        return out.getvalue().splitlines()

    def test_selects_on_seeds_zero_to_two_alone(self):
        with tempfile.TemporaryDirectory() as root:
            # lr1e-3-m20 has the higher AUC on seeds 0-2 (30 against 20);
            # lr3e-4-m30's seeds 3 and 4 (1000 each) must not count.
            for seed in range(3):
                self.write(root, "walker2d", "ppo-lr1e-3-m20", seed, 30)
                self.write(root, "walker2d", "ppo-lr3e-4-m30", seed, 20)
                self.write(root, "walker2d", "ppo-sts-rho0.97", seed, 5)
                self.write(root, "walker2d", "ppo-sts-rho0.99", seed, 6)
            for seed in (3, 4):
                self.write(root, "walker2d", "ppo-lr3e-4-m30", seed, 1000)
            # Not grid cells: a KL-form config, and a cell short of seed 2.
            for seed in range(3):
                self.write(root, "walker2d", "ppo-kl", seed, 5000)
            for seed in range(2):
                self.write(root, "walker2d", "ppo-lr1e-4-m40", seed, 5000)
            self.assertEqual(self.best(root), [
                "walker2d ppo-lr1e-3-m20", "walker2d ppo-sts-rho0.99"])


if __name__ == "__main__":
    unittest.main()
