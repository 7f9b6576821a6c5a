"""Fixtures of the Python module's tests: the built binaries (for `shrinkrl
replay` and `shrinkrl eval`, the references) and one small trained run.
CTest (tests/CMakeLists.txt) sets PYTHONPATH to <build>/python and
SHRINKRL_BINARY_DIR to the build tree."""

import os
import subprocess

import pytest


def binary():
    build = os.environ.get("SHRINKRL_BINARY_DIR")
    if not build:
        raise RuntimeError("SHRINKRL_BINARY_DIR: unset; run these tests with ctest -R '^python/'")
    return os.path.join(build, "deploy", "shrinkrl")


def run_shrinkrl(*args, stdin=None):
    done = subprocess.run([binary(), *args], input=stdin, capture_output=True,
                          text=True, timeout=300)
    if done.returncode != 0:
        raise AssertionError(f"shrinkrl {' '.join(args)} exited {done.returncode}: {done.stderr}")
    return done.stdout


@pytest.fixture(scope="session")
def trained_run(tmp_path_factory):
    """An in-process PPO run of InvertedPendulum, 2 000 steps, seed 1."""
    out = tmp_path_factory.mktemp("runs")
    run_shrinkrl("train", "--in-process", "--env", "inverted_pendulum", "--steps", "2000",
                 "--batch-steps", "500", "--eval-every-steps", "1000", "--eval-steps", "500",
                 "--seed", "1", "--out", str(out), "--name", "r")
    return str(out / "r")
