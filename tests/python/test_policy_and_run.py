"""shrinkrl.load_policy and shrinkrl.read_run on a real trained run."""

import os
import re

import numpy as np
import pytest

import shrinkrl
from conftest import run_shrinkrl


def test_deterministic_actions_replay_shrinkrl_evals_episodes(trained_run):
    out = run_shrinkrl("eval", trained_run, "--episodes", "3", "--seed", "4")
    expected = [(float(r), int(n)) for r, n in
                re.findall(r"episode \d+ return (\S+) length (\d+)", out)]
    assert len(expected) == 3
    policy = shrinkrl.load_policy(trained_run)
    env = shrinkrl.make(policy.task, num_envs=1, seed=4)
    obs, _ = env.reset(seed=4)
    got, ret, length = [], 0.0, 0
    while len(got) < 3:
        obs, rewards, terminated, truncated, _ = env.step(policy.act(obs))
        ret += rewards[0]
        length += 1
        if terminated[0] or truncated[0]:
            got.append((ret, length))
            # The next step resets (its action is ignored), as eval does.
            obs = env.step(np.zeros((1, env.spec["act_dim"])))[0]
            ret, length = 0.0, 0
    for (er, el), (gr, gl) in zip(expected, got):
        assert el == gl
        assert f"{gr:.6f}" == f"{er:.6f}"


def test_a_batch_acts_as_its_rows_one_at_a_time(trained_run):
    policy = shrinkrl.load_policy(trained_run)
    obs = np.random.default_rng(0).normal(size=(50, policy.obs_dim))
    batch = policy.act(obs)
    rows = np.concatenate([policy.act(obs[i:i + 1]) for i in range(50)])
    np.testing.assert_array_equal(batch, rows)
    assert batch.shape == (50, policy.act_dim)


def test_the_policy_says_what_it_is(trained_run):
    policy = shrinkrl.load_policy(trained_run)
    assert policy.task == "inverted_pendulum"
    assert policy.hidden == [64, 64]
    assert policy.version > 0
    first = shrinkrl.load_policy(trained_run, checkpoint=1)  # The newest 3 are kept.
    assert first.version < policy.version


def test_stochastic_actions_spread_around_the_mean(trained_run):
    policy = shrinkrl.load_policy(trained_run)
    obs = np.zeros((2000, policy.obs_dim))
    noisy = policy.act(obs, deterministic=False, rng=np.random.default_rng(0))
    mean = policy.act(obs)
    assert abs(np.std(noisy - mean) - 1.0) < 0.1  # log_std near 0 this early.


def test_a_run_without_a_checkpoint_is_file_not_found(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="has no checkpoint"):
        shrinkrl.load_policy(tmp_path / "empty")
    with pytest.raises(FileNotFoundError, match="no such directory"):
        shrinkrl.load_policy(tmp_path / "missing")


def test_a_missing_checkpoint_is_file_not_found(trained_run):
    with pytest.raises(FileNotFoundError, match="ckpt-000099.ckpt"):
        shrinkrl.load_policy(trained_run, checkpoint=99)


def test_observations_of_the_wrong_width_are_refused(trained_run):
    policy = shrinkrl.load_policy(trained_run)
    with pytest.raises(ValueError, match=r"obs: expected a float64 array of shape \(2, 4\)"):
        policy.act(np.zeros((2, 5)))
    with pytest.raises(ValueError, match="obs: expected .* got 1 dimensions"):
        policy.act(np.zeros(4))


def test_read_run_gives_each_csv_as_numpy_columns(trained_run):
    run = shrinkrl.read_run(trained_run, pandas=False)
    assert run["config"]["env"] == "inverted_pendulum"
    assert "git_commit" in run["provenance"]
    metrics = run["metrics"]
    np.testing.assert_array_equal(metrics["iteration"], [0, 1, 2, 3])
    np.testing.assert_array_equal(metrics["env_steps"], [500, 1000, 1500, 2000])
    assert metrics["iteration"].dtype == np.float64
    assert len(run["eval"]["eval_return_mean"]) == 2
    assert len(run["inner"]["iteration"]) > 4


def test_read_run_pandas_frames_hold_the_same_columns(trained_run):
    pd = pytest.importorskip("pandas")
    frames = shrinkrl.read_run(trained_run, pandas=True)
    arrays = shrinkrl.read_run(trained_run, pandas=False)
    assert isinstance(frames["metrics"], pd.DataFrame)
    for name in ("metrics", "eval", "inner"):
        assert list(frames[name].columns) == list(arrays[name].keys())
        np.testing.assert_array_equal(frames[name]["iteration"].to_numpy(dtype=float),
                                      arrays[name]["iteration"])


def test_read_run_of_a_folder_that_is_no_run_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="no config.json"):
        shrinkrl.read_run(tmp_path)
    with pytest.raises(FileNotFoundError, match="no such directory"):
        shrinkrl.read_run(os.path.join(tmp_path, "missing"))
