"""The evidence of docs/RESULTS.md (issue 14): finished runs' small files
kept under docs/results/<task>/<config>/seed<N>/, and the table made from
them alone.

    /usr/bin/python3 tests/bench/results.py collect RUNS_DIR [RESULTS_DIR]
    /usr/bin/python3 tests/bench/results.py table [RESULTS_DIR] [--seeds LO-HI]
    /usr/bin/python3 tests/bench/results.py samples [RESULTS_DIR] [SELECTION]
    /usr/bin/python3 tests/bench/results.py train-returns [RESULTS_DIR]
    /usr/bin/python3 tests/bench/results.py figure [RESULTS_DIR] [OUT_DIR] [--seeds LO-HI] [--task TASK]
    /usr/bin/python3 tests/bench/results.py compare [RESULTS_DIR] [SELECTION]
    /usr/bin/python3 tests/bench/results.py grid [RESULTS_DIR] [--best]
    /usr/bin/python3 tests/bench/results.py metric RESULTS_DIR TASK/CONFIG COLUMN

`collect` copies metrics.csv, eval.csv, config.json and provenance.json
of every finished run in RUNS_DIR (a `shrinkrl sweep --out` folder whose
run names are <task>-<config>-s<seed>, as in tests/bench/sweeps/
paper.plan) into RESULTS_DIR (default docs/results). A run is finished when
metrics.csv reaches config.json's step budget. Unfinished ones are listed
and left out. `table` prints one Markdown row per (task, config): seeds,
final return (mean of the last 3 evaluations) and AUC (mean of all
evaluations), each as mean ± sample std over seeds, then the means over
seeds of α⁺, ℓ/p and wall time. `samples` prints, per task, PPO's mean
final return over seeds and the first evaluation at which each config's
seed-mean curve reaches it (the goal "PPO's final return with ≤ 70 % of
the samples", as a ratio to PPO's own first step). `train-returns`
prints, per (task, config), the mean return of the training episodes
(the sampling policy, not the mean policy of the evaluations) that ended
in the last 5 % of the step budget, mean ± sample std over seeds (what
CleanRL's training script logs). `figure` writes
learning_curves.png (one panel per task, three a row: mean evaluation
return against environment steps with a ±1 sample-std band over seeds,
one line per config) and alpha.png (mean α⁺ per iteration over seeds)
into OUT_DIR (default docs/figures/results), of the seeds in --seeds and
the one task --task names when given. `compare` prints, for each
task and each config other than `ppo`, the config against that task's
`ppo`, for AUC and for final return: the seeds of each (n₁ config, n₂
PPO), the difference of the means over seeds ± its standard error
sqrt(s₁²/n₁ + s₂²/n₂) (as in RESULTS.md), Welch–Satterthwaite degrees of
freedom with the two-sided 95 % Student t quantile at them (the multiple
of the SE a 95 % interval needs), and the exact two-sided p of the
Wilcoxon–Mann–Whitney rank-sum test (`mann_whitney_exact`).
SELECTION (`compare` and `samples`) is `--seeds LO-HI`, which keeps the
runs seed<LO>..seed<HI> alone (`table` takes it too), and any number of TASK:CONFIG:BASELINE
pairs, which replace "every config against `ppo`" by those comparisons,
each config against its own baseline (an `against` column then names
it). `grid`
prints the tuning grid of tests/bench/sweeps/protocol.plan (configs named
ppo-lr<LR>-m<M>, ppo-sts-rho<RHO>, ppo-mbs-tp<T>) on the selection seeds
0-2 alone: per (task, method), each cell's AUC and final return over those
seeds, the cell of the highest mean AUC marked selected; with --best only
"task config" of each selected cell, one per line (what
tests/bench/sweeps/make_heldout_plan.sh reads).
`metric` prints, per seed of TASK/CONFIG, the median, minimum and
maximum over iterations of one metrics.csv column (docs/design.md lists
them), the iteration of the maximum, and the sum (of `eval_s`: the
run's seconds of evaluation).
"""
import csv
import json
import math
import os
import re
import shutil
import statistics
import sys
from collections import defaultdict

from summarize_runs import column, fmt as fmt_number, mean

FILES = ("metrics.csv", "eval.csv", "config.json", "provenance.json")
NAME = re.compile(r"^([a-z0-9]+)-(.+)-s(\d+)$")


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def std(values):
    if len(values) < 2:
        return float("nan")
    m = mean(values)
    return math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1))


def finished(run):
    try:
        with open(os.path.join(run, "config.json")) as f:
            budget = int(json.load(f)["steps"])  # A string: JSON of an int64.
        metrics = rows(os.path.join(run, "metrics.csv"))
    except (OSError, KeyError, ValueError):
        return False
    return bool(metrics) and int(metrics[-1]["env_steps"]) >= budget


def collect(runs_dir, results_dir):
    for name in sorted(os.listdir(runs_dir)):
        run = os.path.join(runs_dir, name)
        match = NAME.match(name)
        if not os.path.isdir(run) or not match:
            continue
        if not finished(run):
            print(f"{name}: not finished, left out")
            continue
        task, config, seed = match.groups()
        dest = os.path.join(results_dir, task, config, f"seed{seed}")
        os.makedirs(dest, exist_ok=True)
        for f in FILES:
            shutil.copyfile(os.path.join(run, f), os.path.join(dest, f))
        print(f"{name} -> {dest}")


def digits_for(value):
    """Decimals for about 3 significant digits of a return (Reacher's are
    near -5, Hopper's in the thousands)."""
    return 0 if abs(value) >= 100 else 1 if abs(value) >= 10 else 2


def fmt(values):
    m, s = mean(values), std(values)
    if m != m:
        return "—"
    d = digits_for(m)
    return f"{m:.{d}f}" + ("" if s != s else f" ± {s:.{d}f}")


def in_seeds(run, seeds):
    """Whether run dir seed<N> is in `seeds` (a range, or None: all)."""
    return seeds is None or int(os.path.basename(run)[len("seed"):]) in seeds


def table(results_dir, seeds=None):
    header = ["task", "config", "seeds", "final return", "AUC",
              "mean α⁺", "mean ℓ/p", "wall s"]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for task, config, runs in configs(results_dir):
        runs = [r for r in runs if in_seeds(r, seeds)]
        if not runs:
            continue
        final, auc, alpha, ell, wall = [], [], [], [], []
        for run in runs:
            returns = column(rows(os.path.join(run, "eval.csv")),
                             "eval_return_mean")
            metrics = rows(os.path.join(run, "metrics.csv"))
            final.append(mean(returns[-3:]))
            auc.append(mean(returns))
            alpha.append(mean(column(metrics, "alpha")))
            ell.append(mean(column(metrics, "ell_over_p")))
            wall.append(float(metrics[-1]["wall_s"]))
        alpha = [a for a in alpha if a == a]
        ell = [e for e in ell if e == e]
        names = ", ".join(os.path.basename(r)[4:] for r in runs)
        print(f"| {task} | {config} | {names} | {fmt(final)} | {fmt(auc)} | "
              f"{fmt_number(mean(alpha))} | {fmt_number(mean(ell))} | "
              f"{fmt_number(mean(wall), 0)} |")


def final_returns(runs):
    return [mean(column(rows(os.path.join(r, "eval.csv")),
                        "eval_return_mean")[-3:]) for r in runs]


def aucs(runs):
    """Each run's AUC, the mean of all its evaluations (as in `table`)."""
    return [mean(column(rows(os.path.join(r, "eval.csv")),
                        "eval_return_mean")) for r in runs]


def welch(a, b):
    """(mean(a) − mean(b), its standard error sqrt(s_a²/n_a + s_b²/n_b)
    with s the sample std, the Welch–Satterthwaite degrees of freedom
    (s_a²/n_a + s_b²/n_b)² / ((s_a²/n_a)²/(n_a − 1) + (s_b²/n_b)²/(n_b − 1))).
    The df is nan where either sample has fewer than 2 values or both
    have no spread."""
    diff = mean(a) - mean(b)
    if len(a) < 2 or len(b) < 2:
        return diff, float("nan"), float("nan")
    va, vb = std(a) ** 2 / len(a), std(b) ** 2 / len(b)
    se = math.sqrt(va + vb)
    denominator = va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1)
    df = (va + vb) ** 2 / denominator if denominator > 0 else float("nan")
    return diff, se, df


def _incomplete_beta(x, a, b):
    """The regularized incomplete beta function I_x(a, b), by its continued
    fraction (modified Lentz), to about 1e-14."""
    if x <= 0:
        return 0.0
    if x >= 1:
        return 1.0
    if x > (a + 1) / (a + b + 2):  # The fraction converges fast below this.
        return 1.0 - _incomplete_beta(1.0 - x, b, a)
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
                     + a * math.log(x) + b * math.log1p(-x)) / a
    tiny = 1e-300
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    f = d
    for m in range(1, 1000):
        for numerator in (m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
                          -(a + m) * (a + b + m) * x
                          / ((a + 2 * m) * (a + 2 * m + 1))):
            d = 1.0 + numerator * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + numerator / c
            c = c if abs(c) > tiny else tiny
            f *= c * d
        if abs(c * d - 1.0) < 1e-15:
            break
    return front * f


def t_cdf(t, df):
    """P(T ≤ t) for Student's t with df (real, > 0) degrees of freedom."""
    tail = 0.5 * _incomplete_beta(df / (df + t * t), df / 2, 0.5)
    return 1.0 - tail if t > 0 else tail


def t_quantile(q, df):
    """The t with t_cdf(t, df) = q, 0 < q < 1, by bisection."""
    if q < 0.5:
        return -t_quantile(1.0 - q, df)
    lo, hi = 0.0, 1.0
    while t_cdf(hi, df) < q:
        hi *= 2
    for _ in range(200):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if t_cdf(mid, df) < q else (lo, mid)
    return (lo + hi) / 2


def mann_whitney_exact(a, b):
    """(U, p) of the exact two-sided Wilcoxon–Mann–Whitney rank-sum test of
    a against b. The pooled values are ranked, tied values sharing their
    mid-rank; U = (a's rank sum) − n_a(n_a + 1)/2, the number of pairs with
    a's value above b's, ties counting ½. p is the share of all
    C(n_a + n_b, n_a) ways to split the pooled values, with their ranks,
    into groups of n_a and n_b whose |U − n_a n_b / 2| is at least the
    observed one (the permutation distribution of U, so exact with ties
    too). The splits are counted by rank sum, not listed one by one, which
    gives the same counts in integers."""
    n_a, pooled = len(a), sorted(a + b)
    n = len(pooled)
    # Twice each value's mid-rank: positions i..j (1-based) tied give i + j.
    doubled, i = {}, 0
    while i < n:
        j = i
        while j + 1 < n and pooled[j + 1] == pooled[i]:
            j += 1
        doubled[pooled[i]] = (i + 1) + (j + 1)
        i = j + 1
    # counts[k][s]: subsets of k of the values seen so far with doubled
    # rank sum s.
    counts = [defaultdict(int) for _ in range(n_a + 1)]
    counts[0][0] = 1
    for seen, value in enumerate(a + b):
        r = doubled[value]
        for k in range(min(seen + 1, n_a), 0, -1):
            for s, c in list(counts[k - 1].items()):
                counts[k][s + r] += c
    observed = sum(doubled[v] for v in a)
    centre = n_a * (n + 1)  # Twice the rank sum's mean under no difference.
    extreme = sum(c for s, c in counts[n_a].items()
                  if abs(s - centre) >= abs(observed - centre))
    u = observed / 2 - n_a * (n_a + 1) / 2
    return u, extreme / math.comb(n, n_a)


def fmt_difference(diff, se):
    """diff ± se, with 3 significant digits of the SE."""
    if diff != diff:
        return "—"
    if se != se or se == 0:
        return f"{diff:+.{digits_for(diff)}f}"
    d = max(0, 2 - math.floor(math.log10(se)))
    return f"{diff:+.{d}f} ± {se:.{d}f}".replace("-", "−")


def fmt_p(p):
    return "—" if p != p else f"{p:.2g}"


def select(results_dir, seeds, pairs):
    """[(task, config, runs, baseline, baseline runs)]: the pairs, or every
    config against its task's `ppo`; runs restricted to `seeds` (a range,
    or None for all). A pair naming a missing config is an error."""
    entries = {(t, c): [r for r in runs if in_seeds(r, seeds)]
               for t, c, runs in configs(results_dir)}
    if not pairs:
        pairs = [(t, c, "ppo") for t, c in sorted(entries)
                 if c != "ppo" and entries[(t, c)] and entries.get((t, "ppo"))]
    out = []
    for task, config, baseline in pairs:
        for c in (config, baseline):
            if not entries.get((task, c)):
                sys.exit(f"results.py: no runs of {task}/{c} in "
                         f"{results_dir} (for {task}:{config}:{baseline})")
        out.append((task, config, entries[(task, config)], baseline,
                    entries[(task, baseline)]))
    return out


def compare(results_dir, seeds=None, pairs=()):
    header = ["task", "config"] + (["against"] if pairs else []) + [
        "n₁", "n₂", "ΔAUC ± SE", "Welch df", "t₀.₉₇₅", "p (rank)",
        "Δfinal ± SE", "Welch df", "t₀.₉₇₅", "p (rank)"]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for task, config, runs, baseline, base in select(results_dir, seeds,
                                                     pairs):
        row = [task, config] + ([baseline] if pairs else []) + [
            str(len(runs)), str(len(base))]
        for values in (aucs, final_returns):
            a, b = values(runs), values(base)
            diff, se, df = welch(a, b)
            row += [fmt_difference(diff, se),
                    "—" if df != df else f"{df:.1f}",
                    "—" if df != df else f"{t_quantile(0.975, df):.2f}",
                    fmt_p(mann_whitney_exact(a, b)[1])]
        print("| " + " | ".join(row) + " |")


GRID_CELL = re.compile(r"^(ppo(?:-sts|-mbs)?)-(lr[0-9e.+-]+-m\d+|rho[\d.]+|tp\d+)$")
SELECTION_SEEDS = ("seed0", "seed1", "seed2")


def grid_cells(results_dir):
    """{(task, method): [(config, its seed-0-2 run dirs)]} of the grid's
    cells that have all three selection seeds."""
    cells = defaultdict(list)
    for task, config, runs in configs(results_dir):
        match = GRID_CELL.match(config)
        chosen = [r for r in runs if os.path.basename(r) in SELECTION_SEEDS]
        if match and len(chosen) == len(SELECTION_SEEDS):
            cells[(task, match.group(1))].append((config, chosen))
    return cells


def grid_best(results_dir):
    """{(task, method): config} of the highest mean AUC over seeds 0-2."""
    return {key: max(cells, key=lambda c: mean(aucs(c[1])))[0]
            for key, cells in grid_cells(results_dir).items()}


def grid(results_dir, best_only):
    best = grid_best(results_dir)
    if best_only:
        for (task, _), config in sorted(best.items()):
            print(task, config)
        return
    print("| task | method | cell | AUC, seeds 0-2 | final return, seeds 0-2 "
          "| selected |")
    print("|---|---|---|---|---|---|")
    for (task, method), cells in sorted(grid_cells(results_dir).items()):
        for config, runs in cells:
            cell = config[len(method) + 1:]
            mark = "**yes**" if best[(task, method)] == config else ""
            print(f"| {task} | {method} | {cell} | {fmt(aucs(runs))} | "
                  f"{fmt(final_returns(runs))} | {mark} |")


def first_reaching(runs, target):
    """The first evaluation step at which the seed-mean curve of `runs`
    reaches `target`, or None."""
    steps, m, _ = across_seeds(runs, "eval.csv", "env_steps",
                               "eval_return_mean")
    return next((x for x, y in zip(steps, m) if y >= target), None)


def samples(results_dir, seeds=None, pairs=()):
    groups = defaultdict(list)  # (task, baseline) -> [(config, runs)]
    for task, config, runs, baseline, base in select(results_dir, seeds,
                                                     pairs):
        if not groups[(task, baseline)]:
            groups[(task, baseline)].append((baseline, base))
        groups[(task, baseline)].append((config, runs))
    against = ["against"] if pairs else []
    print("| " + " | ".join(["task", "config"] + against + [
        "seeds", "its final return" if pairs else "PPO's final return",
        "first reached at", "× its steps" if pairs else "× PPO's steps"])
        + " |")
    print("|" + "---|" * (6 + len(against)))
    for (task, baseline), members in sorted(groups.items()):
        target = mean(final_returns(members[0][1]))
        own = first_reaching(members[0][1], target)
        rows_out = []
        for config, runs in members:
            step = first_reaching(runs, target)
            ratio = ("—" if step is None or own is None
                     else f"{step / own:.2f}")
            rows_out.append((config, [task, config]
                             + ([baseline] if pairs else []) + [
                str(len(runs)), f"{target:.{digits_for(target)}f}",
                "never" if step is None else str(step), ratio]))
        for _, row in sorted(rows_out):
            print("| " + " | ".join(row) + " |")


def late_training_return(run):
    """Mean return of the training episodes ending in the last 5 % of the
    run's step budget (each iteration's mean weighted by its episodes)."""
    with open(os.path.join(run, "config.json")) as f:
        budget = int(json.load(f)["steps"])  # A string: JSON of an int64.
    late = [r for r in rows(os.path.join(run, "metrics.csv"))
            if int(r["env_steps"]) > 0.95 * budget and r["train_return"]]
    episodes = sum(float(r["train_episodes"]) for r in late)
    if not episodes:
        return float("nan")
    return sum(float(r["train_return"]) * float(r["train_episodes"])
               for r in late) / episodes


def train_returns(results_dir):
    print("| task | config | seeds | training return, last 5 % of steps |")
    print("|---|---|---|---|")
    for task, config, runs in configs(results_dir):
        print(f"| {task} | {config} | {len(runs)} | "
              f"{fmt([late_training_return(r) for r in runs])} |")


def configs(results_dir):
    """(task, config, [run dirs]) for every config folder with seeds."""
    for task in sorted(os.listdir(results_dir)):
        task_dir = os.path.join(results_dir, task)
        if not os.path.isdir(task_dir):
            continue
        for config in sorted(os.listdir(task_dir)):
            runs = sorted(os.path.join(task_dir, config, d)
                          for d in os.listdir(os.path.join(task_dir, config))
                          if d.startswith("seed"))
            if runs:
                yield task, config, runs


def across_seeds(runs, filename, x_name, y_name):
    """Steps shared by every run, with the mean and std of y over runs."""
    series = []
    for run in runs:
        table = rows(os.path.join(run, filename))
        series.append({int(r[x_name]): float(r[y_name]) for r in table
                       if r.get(y_name, "") != ""})
    steps = sorted(set.intersection(*(set(s) for s in series)))
    ys = [[s[x] for s in series] for x in steps]
    return steps, [mean(y) for y in ys], [std(y) for y in ys]


def figure(results_dir, out_dir, seeds=None, only_task=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    entries = [(t, c, [r for r in runs if in_seeds(r, seeds)])
               for t, c, runs in configs(results_dir)
               if only_task is None or t == only_task]
    entries = [e for e in entries if e[2]]
    if not entries:
        sys.exit(f"results.py: no runs to draw in {results_dir}")
    tasks = sorted({task for task, _, _ in entries})
    # One colour per config in every panel.
    colours = {c: f"C{i}" for i, c in
               enumerate(sorted({config for _, config, _ in entries}))}
    os.makedirs(out_dir, exist_ok=True)
    for name, filename, y_name, title in (
            ("learning_curves.png", "eval.csv", "eval_return_mean",
             "evaluation return"),
            ("alpha.png", "metrics.csv", "alpha", "α⁺ (mean over seeds)")):
        # At most three panels a row, so that six tasks stay readable.
        cols = min(3, len(tasks))
        grid_rows = math.ceil(len(tasks) / cols)
        fig, axes = plt.subplots(grid_rows, cols, squeeze=False,
                                 figsize=(6 * cols, 4.5 * grid_rows))
        for ax in axes.flat[len(tasks):]:
            ax.set_visible(False)
        for ax, task in zip(axes.flat, tasks):
            for _, config, runs in (e for e in entries if e[0] == task):
                steps, m, s = across_seeds(runs, filename, "env_steps", y_name)
                if not steps:
                    continue
                label = f"{config} ({len(runs)} seeds)"
                ax.plot(steps, m, label=label, color=colours[config])
                if y_name == "eval_return_mean" and len(runs) > 1:
                    ax.fill_between(steps, [a - b for a, b in zip(m, s)],
                                    [a + b for a, b in zip(m, s)], alpha=0.2,
                                    linewidth=0, color=colours[config])
            ax.set_title(f"{task}: {title}")
            ax.set_xlabel("environment steps")
            ax.grid(True, alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize="small")
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, name), dpi=100)
        plt.close(fig)
        print(os.path.join(out_dir, name))


def metric(results_dir, task_config, column):
    entries = {f"{t}/{c}": runs for t, c, runs in configs(results_dir)}
    if task_config not in entries:
        sys.exit(f"results.py: no runs of {task_config} in {results_dir}")
    print(f"| seed | iterations | median {column} | min | max "
          "| at iteration | sum |")
    print("|---|---|---|---|---|---|---|")
    for run in entries[task_config]:
        table = [r for r in rows(os.path.join(run, "metrics.csv"))
                 if r.get(column, "") != ""]
        if not table:
            sys.exit(f"results.py: {run}/metrics.csv has no {column!r} values")
        values = sorted(float(r[column]) for r in table)
        top = max(table, key=lambda r: float(r[column]))
        print(f"| {os.path.basename(run)[len('seed'):]} | {len(values)} | "
              f"{statistics.median(values):.4g} | {values[0]:.4g} | "
              f"{values[-1]:.4g} | {top['iteration']} | {sum(values):.4g} |")


def selection(args):
    """(results dir, seed range or None, [(task, config, baseline)]) of
    `[RESULTS_DIR] [--seeds LO-HI] [TASK:CONFIG:BASELINE ...]`."""
    results_dir, seeds, pairs = "docs/results", None, []
    rest = list(args)
    if "--seeds" in rest:
        i = rest.index("--seeds")
        bounds = rest[i + 1].split("-") if i + 1 < len(rest) else []
        if len(bounds) != 2 or not all(b.isdigit() for b in bounds):
            sys.exit("results.py: --seeds wants LO-HI, e.g. --seeds 10-14")
        seeds = range(int(bounds[0]), int(bounds[1]) + 1)
        del rest[i:i + 2]
    for arg in rest:
        if arg.count(":") == 2 and all(arg.split(":")):
            pairs.append(tuple(arg.split(":")))
        elif arg is rest[0] and not arg.startswith("-"):
            results_dir = arg
        else:
            sys.exit(f"results.py: {arg!r} is neither RESULTS_DIR (first) "
                     "nor a TASK:CONFIG:BASELINE pair\n\n" + __doc__)
    return results_dir, seeds, pairs


def main(argv):
    if len(argv) >= 2 and argv[1] == "collect" and len(argv) in (3, 4):
        collect(argv[2], argv[3] if len(argv) == 4 else "docs/results")
    elif len(argv) >= 2 and argv[1] == "table":
        results_dir, seeds, pairs = selection(argv[2:])
        if pairs:
            sys.exit("results.py: table takes no TASK:CONFIG:BASELINE pairs")
        table(results_dir, seeds)
    elif len(argv) == 5 and argv[1] == "metric":
        metric(argv[2], argv[3], argv[4])
    elif len(argv) >= 2 and argv[1] in ("samples", "compare"):
        results_dir, seeds, pairs = selection(argv[2:])
        (samples if argv[1] == "samples" else compare)(results_dir, seeds,
                                                      pairs)
    elif (len(argv) >= 2 and argv[1] == "train-returns"
          and len(argv) in (2, 3)):
        train_returns(argv[2] if len(argv) == 3 else "docs/results")
    elif len(argv) >= 2 and argv[1] == "figure":
        rest, task = list(argv[2:]), None
        if "--task" in rest:
            i = rest.index("--task")
            if i + 1 >= len(rest):
                sys.exit("results.py: --task wants a task name, e.g. reacher")
            task = rest[i + 1]
            del rest[i:i + 2]
        seeds = None
        if "--seeds" in rest:
            i = rest.index("--seeds")
            _, seeds, _ = selection(rest[i:i + 2])
            del rest[i:i + 2]
        if len(rest) > 2:
            sys.exit(__doc__)
        figure(rest[0] if rest else "docs/results",
               rest[1] if len(rest) == 2 else "docs/figures/results", seeds,
               task)
    elif len(argv) >= 2 and argv[1] == "grid" and len(argv) in (2, 3, 4):
        rest = argv[2:]
        best_only = "--best" in rest
        dirs = [a for a in rest if a != "--best"]
        if len(dirs) > 1 or len(rest) - len(dirs) > 1:
            sys.exit(__doc__)
        grid(dirs[0] if dirs else "docs/results", best_only)
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv)
