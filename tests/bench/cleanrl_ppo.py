#!/usr/bin/env python3
"""PPO in PyTorch as CleanRL's single-file ppo_continuous_action writes it
(its published MuJoCo hyperparameters), stepping shrinkrl's tasks through
the Python module: what a user would write instead of `shrinkrl train
--preset cleanrl`. Written from those facts for the comparison in
docs/PERFORMANCE.md, "PyTorch PPO against shrinkrl train":

    PYTHONPATH=build/python taskset -c 0 /usr/bin/python3 tests/bench/cleanrl_ppo.py \\
        --task hopper --seed 0 --steps 1000000 --out runs/cleanrl-hopper-s0

One environment, 2048 steps per update, 10 epochs of 32 minibatches, Adam
3e-4 (eps 1e-5) annealed to 0, gamma 0.99, GAE lambda 0.95, clip 0.2 with
the value loss clipped too, value coefficient 0.5, no entropy bonus,
gradient norm 0.5, advantages normalized per minibatch; 64-64 tanh actor
and critic (orthogonal init, gain sqrt 2, 0.01 on the action mean, 1 on
the value), a state-independent log std. Around the env, as CleanRL's
wrappers: actions clipped to the action range, observations normalized by
running statistics and clipped to 10, rewards divided by the running std
of the discounted return and clipped to 10. An episode's end (terminated
or truncated) cuts the bootstrap, as CleanRL does.

Resumable: every --checkpoint-every updates it saves OUT/state.pt
(networks, optimizer, normalizers, RNGs, counters, wall time so far) and
starts from it when present (the environment starts a new episode).
OUT/progress.csv gets one row per update: env steps, wall seconds, the
mean return of the episodes finished in that update."""

import argparse
import csv
import os
import sys
import time

import numpy as np
import torch
from torch import nn
from torch.distributions.normal import Normal


class RunningMeanStd:
    """Parallel-update running mean and variance (CleanRL's wrappers')."""

    def __init__(self, shape=()):
        self.mean = np.zeros(shape)
        self.var = np.ones(shape)
        self.count = 1e-4

    def update(self, x):
        batch_mean, batch_var, n = np.mean(x, 0), np.var(x, 0), x.shape[0]
        delta = batch_mean - self.mean
        total = self.count + n
        self.mean = self.mean + delta * n / total
        m2 = self.var * self.count + batch_var * n + delta ** 2 * self.count * n / total
        self.var = m2 / total
        self.count = total

    def state(self):
        return {"mean": self.mean, "var": self.var, "count": self.count}

    def load(self, s):
        self.mean, self.var, self.count = s["mean"], s["var"], s["count"]


def layer(i, o, std=np.sqrt(2)):
    lin = nn.Linear(i, o)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.constant_(lin.bias, 0.0)
    return lin


class Agent(nn.Module):
    def __init__(self, obs_dim, act_dim):
        super().__init__()
        self.critic = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(),
                                    layer(64, 1, std=1.0))
        self.actor_mean = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(),
                                        layer(64, act_dim, std=0.01))
        self.actor_logstd = nn.Parameter(torch.zeros(1, act_dim))

    def value(self, x):
        return self.critic(x)

    def act(self, x, action=None):
        mean = self.actor_mean(x)
        dist = Normal(mean, torch.exp(self.actor_logstd.expand_as(mean)))
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(1), dist.entropy().sum(1), self.critic(x)


class Env:
    """One shrinkrl env with CleanRL's wrappers and same-step reset (the
    module resets at the next step: that step is taken at once and not
    counted)."""

    def __init__(self, shrinkrl, task, seed, gamma):
        self.env = shrinkrl.make(task, num_envs=1, seed=seed, num_threads=1)
        self.low = np.asarray(self.env.single_action_space.low)
        self.high = np.asarray(self.env.single_action_space.high)
        self.obs_rms = RunningMeanStd(self.env.single_observation_space.shape)
        self.ret_rms = RunningMeanStd()
        self.gamma = gamma
        self.ret = 0.0
        self.episode_return = 0.0
        self.raw = self.env.reset(seed=seed)[0]

    def observe(self):
        self.obs_rms.update(self.raw)
        return np.clip((self.raw[0] - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + 1e-8), -10, 10)

    def step(self, action):
        a = np.clip(action, self.low, self.high)[None, :]
        self.raw, r, term, trunc, _ = self.env.step(a)
        reward, done = float(r[0]), bool(term[0] or trunc[0])
        self.episode_return += reward
        self.ret = self.ret * self.gamma * (1.0 - float(term[0])) + reward
        self.ret_rms.update(np.array([self.ret]))
        scaled = float(np.clip(reward / np.sqrt(self.ret_rms.var + 1e-8), -10, 10))
        finished = None
        if done:
            finished = self.episode_return
            self.episode_return, self.ret = 0.0, 0.0
            self.raw = self.env.step(np.zeros_like(a))[0]  # The reset.
        return scaled, done, finished


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="hopper")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=1_000_000)
    p.add_argument("--out", required=True)
    p.add_argument("--checkpoint-every", type=int, default=10, help="updates")
    args = p.parse_args(argv)
    import shrinkrl

    num_steps, minibatches, epochs = 2048, 32, 10
    gamma, lam, clip, lr = 0.99, 0.95, 0.2, 3e-4
    torch.set_num_threads(1)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    env = Env(shrinkrl, args.task, args.seed, gamma)
    obs_dim, act_dim = env.env.spec["obs_dim"], env.env.spec["act_dim"]
    agent = Agent(obs_dim, act_dim)
    optimizer = torch.optim.Adam(agent.parameters(), lr=lr, eps=1e-5)
    num_updates = args.steps // num_steps
    os.makedirs(args.out, exist_ok=True)
    state_path = os.path.join(args.out, "state.pt")
    start, global_step, wall_before = 1, 0, 0.0
    if os.path.exists(state_path):
        s = torch.load(state_path)
        agent.load_state_dict(s["agent"])
        optimizer.load_state_dict(s["optimizer"])
        env.obs_rms.load(s["obs_rms"])
        env.ret_rms.load(s["ret_rms"])
        torch.set_rng_state(s["torch_rng"])
        np.random.set_state(s["numpy_rng"])
        start, global_step, wall_before = s["update"] + 1, s["global_step"], s["wall_s"]
        print(f"resuming at update {start} ({global_step} steps)", flush=True)
    progress_path = os.path.join(args.out, "progress.csv")
    if start > 1 and os.path.exists(progress_path):
        # Rows after the checkpoint are redone: drop them.
        with open(progress_path, newline="") as f:
            rows = list(csv.reader(f))
        with open(progress_path, "w", newline="") as f:
            csv.writer(f).writerows([r for r in rows if r[0] == "update" or int(r[0]) < start])
    progress = open(progress_path, "a", newline="")
    writer = csv.writer(progress)
    if start == 1:
        writer.writerow(["update", "env_steps", "wall_s", "episodes", "episode_return_mean"])
    t0 = time.time()
    obs_buf = torch.zeros((num_steps, obs_dim))
    act_buf = torch.zeros((num_steps, act_dim))
    logp_buf, rew_buf, done_buf, val_buf = (torch.zeros(num_steps) for _ in range(4))
    next_obs = torch.tensor(env.observe(), dtype=torch.float32)
    next_done = 0.0
    for update in range(start, num_updates + 1):
        optimizer.param_groups[0]["lr"] = (1.0 - (update - 1.0) / num_updates) * lr
        finished = []
        for t in range(num_steps):
            global_step += 1
            obs_buf[t], done_buf[t] = next_obs, next_done
            with torch.no_grad():
                action, logp, _, value = agent.act(next_obs[None, :])
            val_buf[t], act_buf[t], logp_buf[t] = value.flatten(), action[0], logp
            reward, done, episode = env.step(action[0].numpy().astype(np.float64))
            rew_buf[t] = reward
            if episode is not None:
                finished.append(episode)
            next_obs = torch.tensor(env.observe(), dtype=torch.float32)
            next_done = float(done)
        with torch.no_grad():
            next_value = agent.value(next_obs[None, :]).flatten()
            adv = torch.zeros(num_steps)
            last = 0.0
            for t in reversed(range(num_steps)):
                if t == num_steps - 1:
                    nonterminal, nv = 1.0 - next_done, next_value
                else:
                    nonterminal, nv = 1.0 - done_buf[t + 1], val_buf[t + 1]
                delta = rew_buf[t] + gamma * nv * nonterminal - val_buf[t]
                adv[t] = last = delta + gamma * lam * nonterminal * last
            returns = adv + val_buf
        mb = num_steps // minibatches
        for _ in range(epochs):
            order = np.random.permutation(num_steps)
            for k in range(0, num_steps, mb):
                i = order[k:k + mb]
                _, newlogp, entropy, newvalue = agent.act(obs_buf[i], act_buf[i])
                ratio = (newlogp - logp_buf[i]).exp()
                a = adv[i]
                a = (a - a.mean()) / (a.std() + 1e-8)
                pg = torch.max(-a * ratio, -a * torch.clamp(ratio, 1 - clip, 1 + clip)).mean()
                newvalue = newvalue.view(-1)
                clipped = val_buf[i] + torch.clamp(newvalue - val_buf[i], -clip, clip)
                v_loss = 0.5 * torch.max((newvalue - returns[i]) ** 2,
                                         (clipped - returns[i]) ** 2).mean()
                loss = pg - 0.0 * entropy.mean() + 0.5 * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), 0.5)
                optimizer.step()
        wall = wall_before + time.time() - t0
        writer.writerow([update, global_step, f"{wall:.3f}", len(finished),
                         f"{np.mean(finished):.3f}" if finished else ""])
        progress.flush()
        if update % args.checkpoint_every == 0 or update == num_updates:
            tmp = state_path + ".tmp"
            torch.save({"agent": agent.state_dict(), "optimizer": optimizer.state_dict(),
                        "obs_rms": env.obs_rms.state(), "ret_rms": env.ret_rms.state(),
                        "torch_rng": torch.get_rng_state(), "numpy_rng": np.random.get_state(),
                        "update": update, "global_step": global_step, "wall_s": wall}, tmp)
            os.replace(tmp, state_path)
        if finished:
            print(f"update {update}/{num_updates} steps {global_step} wall {wall:.0f}s "
                  f"return {np.mean(finished):.1f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
