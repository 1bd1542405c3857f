"""PyTorch (CPU, float64, one thread) at the sizes of crates/irl-deep/benches/nn.rs.

    /work/venvs/peers/bin/python bench/nn_vs_torch.py [--smoke]

Times, per call: forward + backward of an 8 -> 64 -> 64 -> 2 tanh MLP (gradient of a sum of
outputs times a fixed matrix, as the Rust bench's VJP) at batch 64, 2048, 4096; and the
Fisher-vector product of the mean KL of a categorical policy (8 -> 64 -> 64 -> 4, batch 2048)
the way SB3-contrib's TRPO does it: grad of (grad KL · v), double backward, with the KL
graph built once (as the Rust side runs the forward pass once per `Policy::fisher`).
Run right after `cargo bench -p irl-deep --bench nn` on the same machine and compare. Needs
torch.

--smoke: the same code, each timing over 0.05 s instead of 2 s.
"""
import argparse
import json
import time

import torch

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
MIN_TIME = 0.05 if ap.parse_args().smoke else 2.0

torch.set_num_threads(1)
torch.manual_seed(0)
dt = torch.float64


def mlp(n_out):
    return torch.nn.Sequential(
        torch.nn.Linear(8, 64), torch.nn.Tanh(), torch.nn.Linear(64, 64), torch.nn.Tanh(),
        torch.nn.Linear(64, n_out)).to(dt)


def timeit(f, min_time=MIN_TIME):
    f()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < min_time:
        f()
        n += 1
    return (time.perf_counter() - t0) / n


res = {}
net = mlp(2)
for b in [64, 2048, 4096]:
    x = torch.randn(b, 8, dtype=dt)
    c = torch.randn(b, 2, dtype=dt)

    def step():
        net.zero_grad(set_to_none=True)
        (net(x) * c).sum().backward()

    res[f"forward_backward_b{b}_ms"] = 1e3 * timeit(step)

pol = mlp(4)
x = torch.randn(2048, 8, dtype=dt)
params = list(pol.parameters())
v = [torch.randn_like(p) for p in params]
with torch.no_grad():
    old = torch.log_softmax(pol(x), dim=1)


new = torch.log_softmax(pol(x), dim=1)
kl = (old.exp() * (old - new)).sum(1).mean()
grad_kl = torch.autograd.grad(kl, params, create_graph=True)


def fvp():
    # As SB3-contrib's TRPO: the KL graph and its gradient are built once per update, each
    # conjugate-gradient step differentiates grad_kl · v again (retain_graph).
    gv = sum((gi * vi).sum() for gi, vi in zip(grad_kl, v))
    torch.autograd.grad(gv, params, retain_graph=True)


res["fvp_categorical_b2048_ms"] = 1e3 * timeit(fvp)
print(json.dumps({k: round(v, 4) for k, v in res.items()}))
