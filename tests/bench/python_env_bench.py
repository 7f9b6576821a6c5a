#!/usr/bin/env python3
"""Environment steps per second through the Python module against the C++
Env, on one core, in one run (docs/PERFORMANCE.md, "The Python module"):

    taskset -c 0 /usr/bin/python3 tests/bench/python_env_bench.py BUILD_DIR [--seconds S]

For each of Hopper, HalfCheetah and Humanoid it runs
BUILD_DIR/tests/bench_env_step_bench (the C++ Env, and the C++ actor: Env
plus the policy's forward pass and sampling) and then, with
PYTHONPATH=BUILD_DIR/python, shrinkrl.make(task, num_envs=N, num_threads=1)
for N = 1, 8, 64 and a plain Python loop over 64 single environments, each
stepping a precomputed random action sequence for about S CPU seconds
(time.process_time: the process's CPU time, all of it on the one thread
that steps). Prints a Markdown table of steps/s and the ratio to the C++
Env's and the C++ actor's rate."""

import argparse
import os
import re
import subprocess
import sys
import time

TASKS = ["hopper", "halfcheetah", "humanoid"]


def cpp_rates(build, task):
    """(env steps/s, actor steps/s) from bench_env_step_bench's table."""
    out = subprocess.run([os.path.join(build, "tests", "bench_env_step_bench"),
                          f"--benchmark_filter=env_step/{task}$"],
                         capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells and cells[0] == task and len(cells) >= 7:
            return float(cells[4]), float(cells[6])
    raise RuntimeError(f"bench_env_step_bench printed no row for {task}:\n{out}")


def rate(step, actions, steps_per_call, seconds):
    """Steps per CPU second of step(actions[k]) over the sequence, repeated
    until `seconds` of CPU time have passed."""
    calls, t0 = 0, time.process_time()
    while True:
        for a in actions:
            step(a)
            calls += 1
        elapsed = time.process_time() - t0
        if elapsed >= seconds:
            return calls * steps_per_call / elapsed


def python_rates(shrinkrl, np, task, seconds):
    rows = {}
    rng = np.random.default_rng(1)
    for n in (1, 8, 64):
        env = shrinkrl.make(task, num_envs=n, seed=0, num_threads=1)
        env.reset(seed=0)
        act_dim = env.spec["act_dim"]
        actions = rng.uniform(-1, 1, size=(200, n, act_dim))
        rows[f"make N={n}"] = rate(env.step, actions, n, seconds)
    singles = [shrinkrl.make(task, num_envs=1, seed=i, num_threads=1) for i in range(64)]
    for e in singles:
        e.reset()
    actions = rng.uniform(-1, 1, size=(200, 64, 1, singles[0].spec["act_dim"]))

    def loop(a):
        for e, ai in zip(singles, a):
            e.step(ai)

    rows["loop of 64 single envs"] = rate(loop, actions, 64, seconds)
    return rows


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("build_dir")
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args(argv)
    sys.path.insert(0, os.path.join(args.build_dir, "python"))
    import numpy as np
    import shrinkrl
    print(f"shrinkrl {shrinkrl.__version__} ({shrinkrl.__commit__}); "
          f"CPUs allowed: {sorted(os.sched_getaffinity(0))}")
    print("\n| task | C++ env steps/s | C++ actor steps/s | Python | steps/s | / C++ env | / C++ actor |")
    print("|---|---|---|---|---|---|---|")
    for task in TASKS:
        env_rate, actor_rate = cpp_rates(args.build_dir, task)
        for name, r in python_rates(shrinkrl, np, task, args.seconds).items():
            print(f"| {task} | {env_rate:.0f} | {actor_rate:.0f} | {name} | {r:.0f} | "
                  f"{r / env_rate:.2f} | {r / actor_rate:.2f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
