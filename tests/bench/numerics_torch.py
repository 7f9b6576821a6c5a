"""PyTorch reference for tests/bench/numerics_bench.cc: the same MLP
forward+backward (5 000 x 17 -> 64 -> 64 -> 6, tanh, float32), the same
PPO clipped-surrogate gradient with K sub-batch statistics (one forward, one
backward per sub-batch via autograd), and the same dynamics-model training
step and the rollouts of Imagine (tests/bench/model_server_bench.cc), on
one thread. Prints one line per case:
`name ms_per_iteration`.

Run with Debian's interpreter: /usr/bin/python3 tests/bench/numerics_torch.py
"""
import math
import sys
import time

import torch

torch.set_num_threads(1)
torch.manual_seed(0)
N, OBS, ACT = 5000, 17, 6


def mlp():
    return torch.nn.Sequential(
        torch.nn.Linear(OBS, 64), torch.nn.Tanh(),
        torch.nn.Linear(64, 64), torch.nn.Tanh(),
        torch.nn.Linear(64, ACT))


def timeit(fn, min_seconds=2.0):
    fn()  # Warm-up.
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < min_seconds:
        fn()
        n += 1
    return (time.perf_counter() - start) / n * 1e3


def bench_mlp():
    net = mlp()
    x = torch.randn(N, OBS)
    dy = torch.randn(N, ACT)

    def step():
        net.zero_grad(set_to_none=False)
        net(x).backward(dy)
    return timeit(step)


def bench_ppo(k, N=N):
    net = mlp()
    log_std = torch.zeros(ACT, requires_grad=True)
    params = list(net.parameters()) + [log_std]
    obs = torch.randn(N, OBS)
    with torch.no_grad():
        mean = net(obs)
        actions = mean + torch.randn(N, ACT)
        old_logp = (-0.5 * ((actions - mean) ** 2).sum(1)
                    - 0.5 * ACT * math.log(2 * math.pi))
    adv = torch.randn(N)
    bounds = [N * j // k for j in range(k + 1)]

    def step():
        mean = net(obs)
        std = log_std.exp()
        logp = (-0.5 * (((actions - mean) / std) ** 2).sum(1) - log_std.sum()
                - 0.5 * ACT * math.log(2 * math.pi))
        ratio = (logp - old_logp).exp()
        per = -torch.min(ratio * adv, ratio.clamp(0.8, 1.2) * adv)
        grads = []
        for j in range(k):
            lo, hi = bounds[j], bounds[j + 1]
            piece = per[lo:hi].sum() * (k / N)
            g = torch.autograd.grad(piece, params, retain_graph=j + 1 < k)
            grads.append(torch.cat([t.reshape(-1) for t in g]).double())
        g = torch.stack(grads)
        mean_g = g.mean(0)
        var = g.var(0, unbiased=True) / k if k > 1 else torch.zeros_like(mean_g)
        return mean_g, var
    return timeit(step)


def bench_dynamics_train_step():
    # Hopper's dynamics model: (17 state inputs without root x + 3 actions)
    # -> 512 -> 512 -> 18 deltas, ReLU, MSE, Adam 3e-4, batch 512.
    net = torch.nn.Sequential(
        torch.nn.Linear(20, 512), torch.nn.ReLU(),
        torch.nn.Linear(512, 512), torch.nn.ReLU(),
        torch.nn.Linear(512, 18))
    opt = torch.optim.Adam(net.parameters(), lr=3e-4)
    x = torch.randn(512, 20)
    y = torch.randn(512, 18)

    def step():
        opt.zero_grad(set_to_none=False)
        ((net(x) - y) ** 2).mean().backward()
        opt.step()
    return timeit(step)


def bench_imagine(steps=25000, horizon=30):
    # The rollout part of Imagine on Hopper: ceil(steps / horizon) rollouts
    # of `horizon` steps, each step the policy (11 -> 64 -> 64 -> 3, tanh)
    # on the observation prefix, a Gaussian sample clipped to [-1, 1], the
    # dynamics model (20 -> 512 -> 512 -> 18, ReLU) for the next state and
    # its log-prob; no rewards, termination or chunk assembly (which
    # shrinkrl's Imagine also does), so this is a lower bound on its work.
    policy = torch.nn.Sequential(
        torch.nn.Linear(11, 64), torch.nn.Tanh(),
        torch.nn.Linear(64, 64), torch.nn.Tanh(),
        torch.nn.Linear(64, 3))
    log_std = torch.zeros(3)
    model = torch.nn.Sequential(
        torch.nn.Linear(20, 512), torch.nn.ReLU(),
        torch.nn.Linear(512, 512), torch.nn.ReLU(),
        torch.nn.Linear(512, 18))
    n = -(-steps // horizon)
    start = torch.randn(n, 18)

    @torch.no_grad()
    def rollout():
        s = start
        for _ in range(horizon):
            mean = policy(s[:, :11])
            a = mean + log_std.exp() * torch.randn_like(mean)
            logp = (-0.5 * ((a - mean) / log_std.exp()) ** 2).sum(1)
            s = s + model(torch.cat([s[:, 1:], a.clamp(-1, 1)], 1))
        return s, logp
    return timeit(rollout)


def main():
    print(f"torch {torch.__version__} threads {torch.get_num_threads()}")
    print(f"mlp_forward_backward {bench_mlp():.4f}")
    for k in (1, 16):
        print(f"ppo_gradient_k{k} {bench_ppo(k):.4f}")
    print(f"ppo_gradient_k1_n25000 {bench_ppo(1, 25000):.4f}")
    print(f"dynamics_train_step {bench_dynamics_train_step():.4f}")
    print(f"imagine_25000_h30 {bench_imagine():.4f}")


if __name__ == "__main__":
    sys.exit(main())
