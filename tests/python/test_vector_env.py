"""shrinkrl.make: Gymnasium's vector API over the C++ Env, bit for bit."""

import sys
import threading
import time

import numpy as np
import pytest

import shrinkrl
from conftest import run_shrinkrl


def test_reset_gives_float64_observations_of_the_tasks_size():
    env = shrinkrl.make("hopper", num_envs=4)
    obs, infos = env.reset(seed=0)
    assert obs.shape == (4, 11) and obs.dtype == np.float64
    assert infos == {}
    assert env.single_observation_space.shape == (11,)
    assert env.single_action_space.shape == (3,)
    assert env.observation_space.shape == (4, 11)
    assert env.action_space.shape == (4, 3)
    np.testing.assert_array_equal(env.single_action_space.low, -np.ones(3))
    np.testing.assert_array_equal(env.single_action_space.high, np.ones(3))


def test_step_gives_gymnasiums_five_values():
    env = shrinkrl.make("hopper", num_envs=3)
    env.reset(seed=0)
    obs, rewards, terminated, truncated, infos = env.step(np.zeros((3, 3)))
    assert obs.shape == (3, 11) and obs.dtype == np.float64
    assert rewards.shape == (3,) and rewards.dtype == np.float64
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
    assert infos == {}


def test_a_gym_id_in_any_case_names_the_task():
    assert shrinkrl.make("Hopper-v3").spec["id"] == "hopper"
    assert shrinkrl.make("HOPPER").spec["id"] == "hopper"


def test_a_task_file_names_the_task(tmp_path):
    import os
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(here, "..", "..", "deploy", "examples", "point_reach", "point_reach.textproto")
    env = shrinkrl.make(path, num_envs=2)
    assert env.spec["id"] == "point_reach"
    assert env.reset(seed=1)[0].shape == (2, env.spec["obs_dim"])


def replay(task, seed, actions):
    """`shrinkrl replay`'s rows: step, reward, terminated, observation."""
    lines = "".join(",".join(repr(float(v)) for v in a) + "\n" for a in actions)
    out = run_shrinkrl("replay", "--env", task, "--seed", str(seed), "--reset-noise", "1",
                       stdin=lines)
    return [[float(v) for v in line.split(",")] for line in out.splitlines() if line]


@pytest.mark.parametrize("task", ["hopper", "halfcheetah", "reacher"])
def test_env_i_follows_shrinkrl_replay_with_seed_plus_i_bit_for_bit(task):
    steps, n, seed = 60, 3, 5
    env = shrinkrl.make(task, num_envs=n, seed=seed)
    act_dim = env.spec["act_dim"]
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.2, 1.2, size=(steps, n, act_dim))
    obs, _ = env.reset(seed=seed)
    got = [[] for _ in range(n)]
    done = np.zeros(n, bool)
    for t in range(steps):
        obs, rewards, terminated, truncated, _ = env.step(actions[t])
        for i in range(n):
            if not done[i]:
                got[i].append([t, rewards[i], float(terminated[i]), *obs[i]])
        done |= terminated | truncated
    for i in range(n):
        expected = replay(task, seed + i, actions[:, i, :])
        assert len(expected) == len(got[i])
        for e, g in zip(expected, got[i]):
            assert e == g  # Every float as %.17g prints it: exactly.


def test_an_ended_episode_resets_at_the_next_step_ignoring_its_action():
    # A hopper under full random actions falls within a few dozen steps.
    env_a = shrinkrl.make("hopper", num_envs=1, seed=2)
    env_b = shrinkrl.make("hopper", num_envs=1, seed=2)
    env_a.reset(seed=2)
    env_b.reset(seed=2)
    rng = np.random.default_rng(1)
    for t in range(1000):
        a = rng.uniform(-1, 1, size=(1, 3))
        oa, _, term_a, trunc_a, _ = env_a.step(a)
        env_b.step(a)
        if term_a[0] or trunc_a[0]:
            break
    assert term_a[0], "expected the hopper to fall"
    final = oa.copy()
    ra = env_a.step(np.full((1, 3), 1.0))
    rb = env_b.step(np.full((1, 3), -1.0))
    obs, rewards, terminated, truncated, _ = ra
    assert rewards[0] == 0.0 and not terminated[0] and not truncated[0]
    np.testing.assert_array_equal(obs, rb[0])  # The action was ignored.
    assert not np.array_equal(obs, final)
    assert abs(obs[0, 0] - 1.25) <= 5e-3  # Reset height, within its noise.
    assert env_a.metadata["autoreset_mode"] is not None


def test_a_task_that_never_falls_truncates_at_its_time_limit():
    env = shrinkrl.make("halfcheetah", num_envs=2, seed=0)
    env.reset(seed=0)
    zeros = np.zeros((2, 6))
    for t in range(1000):
        _, _, terminated, truncated, _ = env.step(zeros)
        assert not terminated.any()
        assert truncated.all() == (t == 999), t
    _, rewards, _, truncated, _ = env.step(zeros)
    assert not truncated.any() and (rewards == 0).all()


def test_reset_with_the_same_seed_repeats_and_without_one_continues():
    env = shrinkrl.make("hopper", num_envs=2)
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset()
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert not np.array_equal(a[0], a[1])  # seed + i: each env its own.


def rollout(env, actions):
    env.reset(seed=3)
    return [env.step(a)[0] for a in actions]


def test_step_from_several_python_threads_gives_the_single_thread_results():
    actions = np.random.default_rng(4).uniform(-1, 1, size=(200, 4, 3))
    expected = rollout(shrinkrl.make("hopper", num_envs=4, seed=3), actions)
    envs = [shrinkrl.make("hopper", num_envs=4, seed=3, num_threads=2) for _ in range(4)]
    results = [None] * 4
    threads = [threading.Thread(target=lambda k=k: results.__setitem__(k, rollout(envs[k], actions)))
               for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        for e, g in zip(expected, r):
            np.testing.assert_array_equal(e, g)


def test_one_env_shared_by_threads_serializes_their_steps():
    env = shrinkrl.make("hopper", num_envs=2, seed=0)
    env.reset(seed=0)
    errors = []

    def work():
        try:
            for _ in range(100):
                env.step(np.zeros((2, 3)))
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []


def test_a_python_thread_runs_while_step_runs():
    env = shrinkrl.make("humanoid", num_envs=200, seed=0, num_threads=1)
    env.reset(seed=0)
    actions = np.zeros((200, 17))
    call = {}

    def stepping():
        call["start"] = time.monotonic()
        env.step(actions)
        call["end"] = time.monotonic()

    ticks = []
    interval = sys.getswitchinterval()
    sys.setswitchinterval(0.001)
    try:
        thread = threading.Thread(target=stepping)
        thread.start()
        while thread.is_alive():
            ticks.append(time.monotonic())
    finally:
        sys.setswitchinterval(interval)
    inside = [t for t in ticks if call["start"] < t < call["end"]]
    duration = call["end"] - call["start"]
    assert duration > 0.01, duration  # Long against the 1 ms switch interval.
    # With the GIL held through the call this thread could tick for about
    # one switch interval of it, not through most of it.
    assert inside and (inside[-1] - inside[0]) > 0.6 * duration, (len(inside), duration)


def test_envs_lists_the_built_in_tasks():
    ids = [e["id"] for e in shrinkrl.envs()]
    assert len(ids) == 10 and "hopper" in ids and "humanoid" in ids
    hopper = next(e for e in shrinkrl.envs() if e["id"] == "hopper")
    assert (hopper["obs_dim"], hopper["act_dim"], hopper["gym_id"]) == (11, 3, "Hopper-v3")


def test_the_version_is_shrinkrl_versions():
    assert run_shrinkrl("version").strip() == f"shrinkrl {shrinkrl.__version__}"
    assert shrinkrl.__commit__


def test_the_action_space_samples_actions_inside_it():
    space = shrinkrl.make("hopper", num_envs=2).action_space
    for _ in range(20):
        assert space.contains(space.sample())
    assert not space.contains(np.full((2, 3), 2.0))


# Bad input: a clear exception naming the argument, never a crash.

def test_actions_of_the_wrong_shape_are_refused():
    env = shrinkrl.make("hopper", num_envs=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions: expected a float64 array of shape \(2, 3\), got shape \(3,\)"):
        env.step(np.zeros(3))  # Not broadcast.
    with pytest.raises(ValueError, match=r"got shape \(2, 4\)"):
        env.step(np.zeros((2, 4)))


def test_actions_of_the_wrong_dtype_are_refused():
    env = shrinkrl.make("hopper", num_envs=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="actions: expected a float64 array.*got dtype int64"):
        env.step(np.zeros((2, 3), dtype=np.int64))
    env.step(np.zeros((2, 3), dtype=np.float32))  # Converted.


def test_nan_actions_are_refused():
    env = shrinkrl.make("hopper", num_envs=2)
    env.reset(seed=0)
    a = np.zeros((2, 3))
    a[1, 2] = np.nan
    with pytest.raises(ValueError, match="actions: element 5 is nan; expected finite values"):
        env.step(a)


def test_an_unknown_task_is_refused_with_the_known_ones():
    with pytest.raises(ValueError, match="task: .*hopper"):
        shrinkrl.make("hoppr")


def test_a_missing_task_file_is_file_not_found():
    with pytest.raises(FileNotFoundError, match="no task file 'nowhere/t.textproto'"):
        shrinkrl.make("nowhere/t.textproto")


def test_a_closed_env_refuses_to_step():
    with shrinkrl.make("hopper") as env:
        env.reset(seed=0)
    assert env.closed
    with pytest.raises(RuntimeError, match="step: this VectorEnv is closed"):
        env.step(np.zeros((1, 3)))
    with pytest.raises(RuntimeError, match="reset: this VectorEnv is closed"):
        env.reset()


def test_bad_sizes_and_seeds_are_refused():
    with pytest.raises(ValueError, match="num_envs: expected >= 1, got 0"):
        shrinkrl.make("hopper", num_envs=0)
    with pytest.raises(ValueError, match="seed: expected an int >= 0"):
        shrinkrl.make("hopper", seed=-1)
    with pytest.raises(ValueError, match="reset_noise: expected a finite value >= 0"):
        shrinkrl.make("hopper", reset_noise=float("nan"))


def test_a_malformed_task_file_names_its_line_and_field(tmp_path):
    path = tmp_path / "bad.textproto"
    path.write_text('id: "x"\nbogus_field: 3\n')
    with pytest.raises(ValueError, match=r"bad.textproto:2:12: .*bogus_field"):
        shrinkrl.make(str(path))
