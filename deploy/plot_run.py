#!/usr/bin/python3
"""Plots of shrinkrl run directories (what `shrinkrl plot` runs).

Usage: plot_run.py RUN_DIR [RUN_DIR...] [--out DIR]

Reads each run's metrics.csv and eval.csv (written by `shrinkrl train`) and
writes into the first run directory, or --out:
  learning_curve.png  evaluation return (mean +- std) and training return
  shrinkage.png       alpha, alpha0 and ell/p (runs that shrink)
  model.png           dynamics-model validation loss (PPO-MBS runs)
  gradient_study.png  squared bias, variance and MSE per estimator over
                      training (runs with a gradient-study.csv, written by
                      `shrinkrl gradient-study`; the paper's Figures 1-2)
Several runs are overlaid, one colour per run. Empty CSV cells mean
"undefined" and are drawn as gaps.

Needs only Debian's python3 and python3-matplotlib (Agg backend, no
display, no network). Exit status: 0 written, 2 a directory that is not a run
directory (the message names the missing file or column), 1 anything else.
"""

import argparse
import csv
import json
import math
import os
import sys

PROG = "plot_run.py"
EXIT_FAILURE = 1
EXIT_USAGE = 2

# Columns each file must have for a directory to count as a run directory.
REQUIRED = {
    "metrics.csv": ("env_steps", "train_return"),
    "eval.csv": ("env_steps", "eval_return_mean", "eval_return_std"),
}


class RunDirError(Exception):
    """A path that is not a readable run directory; the message says why."""


def read_csv(path, required):
    """Columns of a CSV file as {name: [float or nan]}."""
    if not os.path.isfile(path):
        raise RunDirError(
            f"{os.path.dirname(path)} is not a run directory: missing file "
            f"{path} (run directories are written by `shrinkrl train`)")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as e:
        raise RunDirError(f"cannot read {path}: {e}") from e
    if not rows:
        raise RunDirError(f"{path} is empty (expected a header line)")
    header = [h.strip() for h in rows[0]]
    for name in required:
        if name not in header:
            raise RunDirError(
                f"{path} has no column '{name}', so its folder is not a run "
                f"directory (columns: {', '.join(header)})")
    columns = {name: [] for name in header}
    for line_number, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        for i, name in enumerate(header):
            cell = row[i].strip() if i < len(row) else ""
            if cell == "":
                columns[name].append(math.nan)
                continue
            try:
                columns[name].append(float(cell))
            except ValueError:
                raise RunDirError(
                    f"{path} line {line_number}: column '{name}' holds "
                    f"'{cell}', expected a number or an empty cell") from None
    return columns


STUDY_CSV = "gradient-study.csv"
STUDY_STATS = (("sq_bias", "squared bias"), ("variance", "variance"),
               ("mse", "MSE"))


def read_study(path):
    """The rows of a run's gradient-study.csv as dicts (numbers as floats,
    empty cells as nan), or [] when it has none."""
    if not os.path.isfile(path):
        return []
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError) as e:
        raise RunDirError(f"cannot read {path}: {e}") from e
    out = []
    for line_number, row in enumerate(rows, start=2):
        parsed = {"estimator": row.get("estimator"), "units": row.get("units")}
        for name in ("env_steps",) + tuple(
                f"{s}{suffix}" for s, _ in STUDY_STATS for suffix in ("", "_se")):
            cell = (row.get(name) or "").strip()
            try:
                parsed[name] = float(cell) if cell else math.nan
            except ValueError:
                raise RunDirError(
                    f"{path} line {line_number}: column '{name}' holds "
                    f"'{cell}', expected a number") from None
        out.append(parsed)
    return out


class Run:
    """One run directory's curves."""

    def __init__(self, path):
        self.path = os.path.normpath(path)
        if not os.path.isdir(self.path):
            raise RunDirError(
                f"{path} is not a directory (expected a run directory with "
                f"metrics.csv and eval.csv)")
        self.metrics = read_csv(os.path.join(self.path, "metrics.csv"),
                                REQUIRED["metrics.csv"])
        self.eval = read_csv(os.path.join(self.path, "eval.csv"),
                             REQUIRED["eval.csv"])
        self.config = {}
        try:
            with open(os.path.join(self.path, "config.json"),
                      encoding="utf-8") as f:
                self.config = json.load(f)
        except (OSError, ValueError):
            pass  # Only used for the legend.
        self.label = os.path.basename(os.path.abspath(self.path))
        self.study = read_study(os.path.join(self.path, STUDY_CSV))

    def has(self, column):
        """Whether metrics.csv has at least one value in `column`."""
        return any(not math.isnan(v) for v in self.metrics.get(column, []))

    def legend(self):
        algo = self.config.get("algo")
        env = self.config.get("env")
        extra = ", ".join(str(x) for x in (env, algo) if x)
        return f"{self.label} ({extra})" if extra else self.label


def unique_labels(runs):
    """Runs with the same folder name are told apart by their parents."""
    names = [r.label for r in runs]
    for run in runs:
        if names.count(run.label) > 1:
            parts = os.path.abspath(run.path).split(os.sep)
            run.label = os.sep.join(parts[-2:])


def style(ax, title, ylabel):
    from matplotlib.ticker import EngFormatter
    ax.set_title(title)
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    ax.xaxis.set_major_formatter(EngFormatter(sep=""))
    ax.grid(True, alpha=0.3)


def line(ax, x, y, **kwargs):
    """A curve with a marker when it has few points (lone points between
    gaps would otherwise not show)."""
    points = sum(1 for v in y if not math.isnan(v))
    if points < 40:
        kwargs.setdefault("marker", "o")
        kwargs.setdefault("markersize", 3)
    return ax.plot(x, y, **kwargs)


def plot_learning_curve(plt, runs, colors, path):
    fig, (ax_eval, ax_train) = plt.subplots(1, 2, figsize=(12, 4.5))
    for run, color in zip(runs, colors):
        x = run.eval["env_steps"]
        mean = run.eval["eval_return_mean"]
        std = run.eval["eval_return_std"]
        if x:
            line(ax_eval, x, mean, color=color, label=run.legend())
            lo = [m - s for m, s in zip(mean, std)]
            hi = [m + s for m, s in zip(mean, std)]
            ax_eval.fill_between(x, lo, hi, color=color, alpha=0.2,
                                 linewidth=0)
        line(ax_train, run.metrics["env_steps"], run.metrics["train_return"],
             color=color, label=run.legend())
    style(ax_eval, "Evaluation return (mean policy, ± std over episodes)",
          "episode return")
    style(ax_train, "Training return (sampling policy)", "episode return")
    if not any(run.eval["env_steps"] for run in runs):
        ax_eval.text(0.5, 0.5, "no evaluations in eval.csv",
                     transform=ax_eval.transAxes, ha="center", va="center")
    for ax in (ax_eval, ax_train):
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def exact_target_ell_over_p(run):
    """E[ℓ]/p for an exact independent target, (K-1)/(K-3) with K gradient
    sub-batches behind Q (common/shrinkage.h); None where it does not apply
    (euclid constant, K <= 3, unknown config)."""
    k = run.config.get("subbatches")
    if run.config.get("js_c") not in ("whitened", "bock", "calibrated"):
        return None
    if not isinstance(k, (int, float)) or k <= 3:
        return None
    return (k - 1) / (k - 3)


def plot_shrinkage(plt, runs, colors, path):
    fig, (ax_alpha, ax_ell) = plt.subplots(1, 2, figsize=(12, 4.5))
    references = set()
    for i, (run, color) in enumerate(zip(runs, colors)):
        x = run.metrics["env_steps"]
        line(ax_alpha, x, run.metrics["alpha"], color=color,
             label=f"{run.legend()}: α⁺")
        if run.has("alpha0"):
            # α₀ is often equal across runs; earlier runs are drawn wider so
            # that the later ones on top do not hide them.
            ax_alpha.plot(x, run.metrics["alpha0"], color=color,
                          linestyle="--", linewidth=1.5 + 2.0 * (len(runs) - 1 - i),
                          alpha=0.8, label=f"{run.legend()}: α₀")
        if run.has("ell_over_p"):
            line(ax_ell, x, run.metrics["ell_over_p"], color=color,
                 label=run.legend())
            if run.has("ell_null_over_p"):
                # The cross-fitted null: what an exact target's ℓ/p should
                # read on this run's own gradients.
                ax_ell.plot(x, run.metrics["ell_null_over_p"], color=color,
                            linestyle="--", linewidth=1.0,
                            label=f"{run.legend()}: null ℓ̂_null/p")
            reference = exact_target_ell_over_p(run)
            if reference is not None:
                references.add(round(reference, 6))
    for reference in sorted(references):
        ax_ell.axhline(reference, color="gray", linestyle=":",
                       label=f"exact independent target ({reference:.3f})")
    style(ax_alpha,
          "James–Stein weight α⁺ on g_c (α₀: what an exact target gets)",
          "weight α (0 = all target, 1 = plain PPO)")
    ax_alpha.set_ylim(-0.03, 1.03)
    style(ax_ell, "Whitened distance ℓ/p between g_c and the target",
          "ℓ / p (dimensionless)")
    for ax in (ax_alpha, ax_ell):
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="small")
        else:
            ax.text(0.5, 0.5, "no values", transform=ax.transAxes,
                    ha="center", va="center")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_model(plt, runs, colors, path):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    positive = True
    for run, color in zip(runs, colors):
        y = run.metrics["model_val_loss"]
        positive = positive and all(v > 0 for v in y if not math.isnan(v))
        line(ax, run.metrics["env_steps"], y, color=color, label=run.legend())
    style(ax, "Dynamics model loss on held-out transitions",
          "validation MSE (normalized targets)")
    if positive:
        ax.set_yscale("log")
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_study(plt, runs, colors, path):
    """One line per (run, estimator) over training, ± 1 standard error;
    rows: whitened then Euclidean units; columns: squared bias, variance,
    MSE (the layout of the paper's Figures 1-2)."""
    units = ("whitened", "euclid")
    fig, axes = plt.subplots(len(units), len(STUDY_STATS), figsize=(15, 8),
                             squeeze=False)
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = ("-", "--", ":", "-.")
    for r, (run, _) in enumerate(zip(runs, colors)):
        estimators = sorted({row["estimator"] for row in run.study})
        for e, estimator in enumerate(estimators):
            label = estimator if len(runs) == 1 else f"{run.label}: {estimator}"
            for u, unit in enumerate(units):
                rows = sorted((row for row in run.study
                               if row["estimator"] == estimator
                               and row["units"] == unit),
                              key=lambda row: row["env_steps"])
                for c, (stat, _) in enumerate(STUDY_STATS):
                    axes[u][c].errorbar(
                        [row["env_steps"] for row in rows],
                        [row[stat] for row in rows],
                        yerr=[row[f"{stat}_se"] for row in rows],
                        color=cycle[e % len(cycle)],
                        linestyle=styles[r % len(styles)], marker="o",
                        markersize=3, capsize=2, label=label)
    for u, unit in enumerate(units):
        for c, (_, title) in enumerate(STUDY_STATS):
            style(axes[u][c], f"{title} ({unit} units)", title)
    axes[0][0].legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv):
    parser = argparse.ArgumentParser(
        prog=PROG, description="Plot shrinkrl run directories.")
    parser.add_argument("runs", nargs="+", metavar="RUN_DIR")
    parser.add_argument("--out", metavar="DIR",
                        help="folder for the PNGs (default: first RUN_DIR)")
    # `shrinkrl plot` passes its own name so that messages read as its own.
    parser.add_argument("--prog", default=PROG, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    prog = args.prog

    try:
        runs = [Run(path) for path in args.runs]
    except RunDirError as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return EXIT_USAGE
    unique_labels(runs)

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        print(f"{prog}: matplotlib is not available to {sys.executable} "
              f"({e}); install Debian's python3-matplotlib", file=sys.stderr)
        return EXIT_FAILURE

    out = args.out or runs[0].path
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as e:
        print(f"{prog}: cannot create --out {out}: {e}", file=sys.stderr)
        return EXIT_FAILURE
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colors = [cycle[i % len(cycle)] for i in range(len(runs))]

    def draw(plot, name, column=None):
        """Draws the runs that have `column` (all when None); False if none
        has it."""
        chosen = [(r, c) for r, c in zip(runs, colors)
                  if column is None or r.has(column)]
        if not chosen:
            return False
        path = os.path.join(out, name)
        plot(plt, [r for r, _ in chosen], [c for _, c in chosen], path)
        print(f"wrote {path}")
        return True

    try:
        draw(plot_learning_curve, "learning_curve.png")
        if not draw(plot_shrinkage, "shrinkage.png", "alpha"):
            print("no shrinkage.png: no run has alpha values "
                  "(plain PPO does not shrink)")
        if not draw(plot_model, "model.png", "model_val_loss"):
            print("no model.png: no run has model_val_loss values "
                  "(only PPO-MBS trains a dynamics model)")
        studied = [(r, c) for r, c in zip(runs, colors) if r.study]
        if studied:
            path = os.path.join(out, "gradient_study.png")
            plot_study(plt, [r for r, _ in studied], [c for _, c in studied],
                       path)
            print(f"wrote {path}")
    except OSError as e:
        print(f"{prog}: cannot write into {out}: {e}", file=sys.stderr)
        return EXIT_FAILURE
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
