"""The evidence of docs/RESULTS.md (issue 14): finished runs' small files
kept under docs/results/<task>/<config>/seed<N>/, and the table made from
them alone.

    /usr/bin/python3 tests/bench/results.py collect RUNS_DIR [RESULTS_DIR]
    /usr/bin/python3 tests/bench/results.py table [RESULTS_DIR]

`collect` copies metrics.csv, eval.csv, config.json and provenance.json
of every finished run in RUNS_DIR (a `shrinkrl sweep --out` folder whose
run names are <task>-<config>-s<seed>, as in tests/bench/sweeps/
paper.plan) into RESULTS_DIR (default docs/results). A run is finished when
metrics.csv reaches config.json's step budget. Unfinished ones are listed
and left out. `table` prints one Markdown row per (task, config): seeds,
final return (mean of the last 3 evaluations) and AUC (mean of all
evaluations), each as mean ± sample std over seeds, then the means over
seeds of α⁺, ℓ/p and wall time.
"""
import csv
import json
import math
import os
import re
import shutil
import sys

FILES = ("metrics.csv", "eval.csv", "config.json", "provenance.json")
NAME = re.compile(r"^([a-z0-9]+)-(.+)-s(\d+)$")


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def column(table, name):
    return [float(r[name]) for r in table if r.get(name, "") != ""]


def mean(values):
    return sum(values) / len(values) if values else float("nan")


def std(values):
    if len(values) < 2:
        return float("nan")
    m = mean(values)
    return math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1))


def finished(run):
    try:
        with open(os.path.join(run, "config.json")) as f:
            budget = json.load(f)["steps"]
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


def fmt(values, digits=0):
    m, s = mean(values), std(values)
    if m != m:
        return "—"
    return f"{m:.{digits}f}" + ("" if s != s else f" ± {s:.{digits}f}")


def table(results_dir):
    header = ["task", "config", "seeds", "final return", "AUC",
              "mean α⁺", "mean ℓ/p", "wall s"]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for task in sorted(os.listdir(results_dir)):
        task_dir = os.path.join(results_dir, task)
        if not os.path.isdir(task_dir):
            continue
        for config in sorted(os.listdir(task_dir)):
            seeds = sorted(d for d in os.listdir(os.path.join(task_dir, config))
                           if d.startswith("seed"))
            final, auc, alpha, ell, wall = [], [], [], [], []
            for seed in seeds:
                run = os.path.join(task_dir, config, seed)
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
            print(f"| {task} | {config} | "
                  f"{', '.join(s[4:] for s in seeds)} | {fmt(final)} | "
                  f"{fmt(auc)} | {fmt(alpha, 2).split(' ±')[0]} | "
                  f"{fmt(ell, 2).split(' ±')[0]} | "
                  f"{fmt(wall).split(' ±')[0]} |")


def main(argv):
    if len(argv) >= 2 and argv[1] == "collect" and len(argv) in (3, 4):
        collect(argv[2], argv[3] if len(argv) == 4 else "docs/results")
    elif len(argv) >= 2 and argv[1] == "table" and len(argv) in (2, 3):
        table(argv[2] if len(argv) == 3 else "docs/results")
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv)
