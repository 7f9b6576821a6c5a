"""Markdown table of finished runs: final return (mean of the last 3
evaluations), AUC (mean evaluation return), wall time, the time split
(runs from before eval_s and prev_checkpoint_s were logged show 0 for
them) and the mean James-Stein diagnostics. Used for docs/training.md.

    /usr/bin/python3 tests/bench/summarize_runs.py RUN_DIR [RUN_DIR...]
"""
import csv
import os
import sys


def column(rows, name):
    return [float(r[name]) for r in rows if r.get(name, "") != ""]


def mean(values):
    return sum(values) / len(values) if values else float("nan")


def fmt(x, digits=2):
    return "—" if x != x else f"{x:.{digits}f}"


def summarize(run):
    with open(os.path.join(run, "metrics.csv")) as f:
        metrics = list(csv.DictReader(f))
    with open(os.path.join(run, "eval.csv")) as f:
        evals = list(csv.DictReader(f))
    returns = column(evals, "eval_return_mean")
    wall = float(metrics[-1]["wall_s"])
    split = {k: sum(column(metrics, k)) for k in
             ("collect_s", "update_s", "imagine_s", "model_wait_s", "eval_s",
              "prev_checkpoint_s")}
    fallbacks = sum(int(r["fallback"]) for r in metrics)
    return [
        os.path.basename(run.rstrip("/")),
        metrics[-1]["env_steps"],
        fmt(mean(returns[-3:]), 0),
        fmt(mean(returns), 0),
        fmt(wall, 0),
        " / ".join(fmt(split[k], 0) for k in split),
        fmt(mean(column(metrics, "alpha"))),
        fmt(mean(column(metrics, "ell_over_p"))),
        fmt(mean(column(metrics, "ell_null_over_p"))),
        fmt(mean(column(metrics, "alpha0"))),
        str(fallbacks),
    ]


def main(runs):
    header = ["run", "env steps", "final return", "AUC", "wall s",
              "collect / update / imagine / model / eval / checkpoint s", "mean α⁺",
              "mean ℓ/p", "mean ℓ̂_null/p", "α₀", "fallbacks"]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for run in runs:
        print("| " + " | ".join(summarize(run)) + " |")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
