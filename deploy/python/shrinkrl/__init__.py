"""shrinkrl from Python: vectorized MuJoCo tasks stepped in C++, trained
policies, and run directories (docs/python.md).

    import shrinkrl
    env = shrinkrl.make("hopper", num_envs=8)
    obs, infos = env.reset(seed=0)
    policy = shrinkrl.load_policy("runs/hopper-ppo-mbs-s0")
    obs, rewards, terminated, truncated, infos = env.step(policy.act(obs))
    run = shrinkrl.read_run("runs/hopper-ppo-mbs-s0")
"""

import csv
import glob
import json
import os

import numpy as np

from . import _core
from ._spaces import Box, batch

__version__ = _core.version
__commit__ = _core.commit  # The source commit the module was built from.

try:
    from gymnasium.vector import AutoresetMode as _AutoresetMode  # type: ignore
    _NEXT_STEP = _AutoresetMode.NEXT_STEP
except ImportError:  # pragma: no cover - depends on the machine
    _NEXT_STEP = "next_step"

__all__ = ["make", "VectorEnv", "load_policy", "Policy", "read_run", "envs",
           "Box", "__version__", "__commit__"]


def envs():
    """The built-in tasks, as `shrinkrl envs` lists them: one dict each with
    id, gym_id, obs_dim, act_dim, model_state_dim, frame_skip,
    max_episode_steps, act_low and act_high."""
    return _core.builtin_tasks()


def make(task, num_envs=1, seed=0, num_threads=0, reset_noise=None):
    """A VectorEnv of `num_envs` copies of `task`: a built-in id ("hopper")
    or Gym id ("Hopper-v3"), any case, or the path of a task file
    (docs/tasks.md).

    Environment i is seeded with seed + i, as Gymnasium seeds a vector env:
    its trajectories are bit for bit those of the C++ Env, and of
    `shrinkrl replay --seed <seed + i>`, under the same actions.
    num_threads: threads that step the environments (0: one per hardware
    thread, at most num_envs). reset_noise: the scale of the task's reset
    noise (None: the task's own, 1.0)."""
    if not isinstance(task, (str, os.PathLike)):
        raise TypeError(f"task: expected a task id or a task file's path, got {type(task).__name__}")
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
        raise TypeError(f"num_envs: expected an int, got {type(num_envs).__name__}")
    return VectorEnv(os.fspath(task), int(num_envs), _seed_arg("seed", seed),
                     int(num_threads), 1.0 if reset_noise is None else float(reset_noise))


def _seed_arg(name, seed):
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{name}: expected an int >= 0, got {seed!r}")
    return int(seed)


class VectorEnv:
    """num_envs environments of one task with Gymnasium's vector API.

    Autoreset is Gymnasium 1.x's default, AutoresetMode.NEXT_STEP: the step
    that ends an episode (terminated or truncated) returns its final
    observation in `obs`; the next step() ignores that environment's action
    and returns its reset observation, reward 0, terminated and truncated
    False. So the final observation is never in `infos`.

    Observations are float64 as the C++ side has them (obs_dim per env);
    actions are (num_envs, act_dim) float64 or float32 arrays of finite
    values, clipped to the action range. `infos` is {} except after a step
    the simulator refused (a MuJoCo warning such as an unstable state):
    then infos["simulator_failed"] (with its mask "_simulator_failed") marks
    the environments whose step returned their last observation, reward 0
    and truncated True.

    Arrays: step() and reset() return new arrays each call, written once by
    the C++ side (no further copy); float32 actions are converted to
    float64 (one copy), float64 C-contiguous actions are read in place."""

    def __init__(self, task, num_envs, seed, num_threads, reset_noise):
        self._core = _core.VectorEnv(_core.load_task(task), num_envs, seed,
                                     reset_noise, num_threads)
        self._closed = False
        spec = self._core.spec
        self.spec = spec
        self.num_envs = num_envs
        self.metadata = {"autoreset_mode": _NEXT_STEP}
        self.single_observation_space = Box(-np.inf, np.inf, shape=(spec["obs_dim"],),
                                            dtype=np.float64)
        self.single_action_space = Box(np.array(spec["act_low"]), np.array(spec["act_high"]),
                                       dtype=np.float64)
        self.observation_space = batch(self.single_observation_space, num_envs)
        self.action_space = batch(self.single_action_space, num_envs)

    @property
    def num_threads(self):
        return self._core.num_threads

    def _check_open(self, what):
        if self._closed:
            raise RuntimeError(f"{what}: this VectorEnv is closed")

    def reset(self, seed=None, options=None):
        """Resets every environment: (obs, infos). With `seed`, environment
        i is first re-seeded with seed + i. `options` is accepted for the
        API and must be None or empty."""
        self._check_open("reset")
        if options:
            raise ValueError(f"options: expected None, got {options!r}")
        if seed is not None:
            seed = _seed_arg("seed", seed)
        return self._core.reset(seed), {}

    def step(self, actions):
        """(obs, rewards, terminated, truncated, infos) after one step of
        every environment (see the class for autoreset)."""
        self._check_open("step")
        obs, rewards, terminated, truncated, failed = self._core.step(np.asarray(actions))
        infos = {}
        if failed.any():
            infos = {"simulator_failed": failed, "_simulator_failed": failed.copy()}
        return obs, rewards, terminated, truncated, infos

    def close(self):
        """Frees the environments; later calls raise RuntimeError."""
        self._closed = True
        self._core = None

    @property
    def closed(self):
        return self._closed

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __repr__(self):
        return f"shrinkrl.VectorEnv({self.spec['id']!r}, num_envs={self.num_envs})"


class Policy:
    """A trained policy of a run: act(obs) gives its actions for a batch of
    observations, with the observation normalizer the policy was trained
    with. Deterministic actions are the mean network's, exactly as the C++
    evaluator (`shrinkrl eval`) computes them."""

    def __init__(self, path):
        self._core = _core.Policy(path)
        self.file = self._core.file
        self.task = self._core.spec["id"]
        self.spec = self._core.spec
        self.version = self._core.version
        self.hidden = list(self._core.hidden)
        self.warning = self._core.warning
        self.obs_dim = self.spec["obs_dim"]
        self.act_dim = self.spec["act_dim"]

    def act(self, obs, deterministic=True, rng=None):
        """Actions, (batch, act_dim) float64, for obs (batch, obs_dim).
        deterministic=False adds the policy's Gaussian noise, drawn from
        `rng` (a numpy Generator; default a fresh unseeded one)."""
        mean = self._core.act(np.asarray(obs))
        if deterministic:
            return mean
        rng = np.random.default_rng() if rng is None else rng
        return mean + np.asarray(self._core.action_std) * rng.standard_normal(mean.shape)

    def __repr__(self):
        return f"shrinkrl.Policy({self.task!r}, version={self.version}, file={self.file!r})"


def load_policy(run_dir, checkpoint=None):
    """The policy of run directory `run_dir`: of its newest checkpoint, or of
    `checkpoint` (an iteration number, or a checkpoint file's path, relative
    to run_dir/checkpoints when it is not a path as given)."""
    run_dir = os.fspath(run_dir)
    if not os.path.exists(run_dir):
        raise FileNotFoundError(f"run_dir: no such directory '{run_dir}'")
    if checkpoint is None:
        path = run_dir
        if os.path.isdir(run_dir) and not glob.glob(os.path.join(run_dir, "checkpoints", "ckpt-*.ckpt")):
            raise FileNotFoundError(
                f"run_dir: '{run_dir}' has no checkpoint (expected checkpoints/ckpt-NNNNNN.ckpt)")
    elif isinstance(checkpoint, (int, np.integer)) and not isinstance(checkpoint, bool):
        path = os.path.join(run_dir, "checkpoints", f"ckpt-{int(checkpoint):06d}.ckpt")
    else:
        path = os.fspath(checkpoint)
        if not os.path.exists(path):
            path = os.path.join(run_dir, "checkpoints", path)
    if checkpoint is not None and not os.path.isfile(path):
        raise FileNotFoundError(f"checkpoint: no checkpoint file '{path}'")
    return Policy(path)


def _number(text):
    try:
        return float(text)
    except ValueError:
        return text


def _read_csv(path, pandas):
    if pandas:
        import pandas as pd  # noqa: F401 - imported only when asked for
        return pd.read_csv(path)
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    columns = {}
    for j, name in enumerate(header):
        values = [_number(r[j]) if j < len(r) else "" for r in body]
        numeric = all(isinstance(v, float) for v in values)
        columns[name] = np.array(values, dtype=np.float64 if numeric else object)
    return columns


def read_run(run_dir, pandas=None):
    """A run directory's files: {"config": dict, "provenance": dict,
    "metrics": ..., "inner": ..., "eval": ...}, each CSV as a dict of column
    name -> NumPy array (float64; object for text columns), or as a
    pandas.DataFrame when `pandas` is True (None: when pandas is
    importable). A file the run has not written is absent from the dict."""
    run_dir = os.fspath(run_dir)
    if not os.path.isdir(run_dir):
        raise FileNotFoundError(f"run_dir: no such directory '{run_dir}'")
    if pandas is None:
        try:
            import pandas as _pd  # noqa: F401
            pandas = True
        except ImportError:
            pandas = False
    out = {}
    for name in ("config", "provenance"):
        path = os.path.join(run_dir, name + ".json")
        if os.path.exists(path):
            with open(path) as f:
                out[name] = json.load(f)
    for name in ("metrics", "inner", "eval"):
        path = os.path.join(run_dir, name + ".csv")
        if os.path.exists(path) and os.path.getsize(path) > 0:
            out[name] = _read_csv(path, pandas)
    if "config" not in out:
        raise FileNotFoundError(f"run_dir: '{run_dir}' has no config.json: not a run directory")
    return out
