"""Reference values of the soft backup and the squashed Gaussian, from scipy and numpy, for
irl-deep's maximum-entropy functions (crates/irl-deep/src/rl/soft.rs, rl/td.rs).

    /work/venvs/peers/bin/python tools/make_soft_fixtures.py

writes crates/irl-deep/tests/fixtures/soft/soft.npz:
  q           float64 (n, 6)   Q-values, scales from 1e-3 to 1e4 so that Q/alpha reaches 1e7
  masked      bool (n, 6)      actions whose Q is -inf (the last one to four of some rows;
                               their q entry is stored as 0)
  alpha       float64 (n,)     temperatures from 1e-3 to 10
  v           float64 (n,)     alpha * scipy.special.logsumexp(q / alpha, axis=1)
  pi          float64 (n, 6)   scipy.special.softmax(q / alpha, axis=1)
  r, gamma    float64 (n,)     rewards and discounts
  terminated  bool (n,)
  y           float64 (n,)     r + gamma * (1 - terminated) * v  (the soft Q target; r alone
                               where terminated)
  u, mu, log_std  float64 (m,)  pre-tanh draws and Gaussian parameters (|u| < 5)
  log_prob    float64 (m,)     scipy.stats.norm.logpdf(u, mu, exp(log_std))
                               - log(1 - tanh(u)^2)  (the squashed density, direct form)
The Rust test crates/irl-deep/tests/soft_fixtures.rs compares.
"""
import os

import numpy as np
from scipy.special import logsumexp, softmax
from scipy.stats import norm

OUT = os.path.join(os.path.dirname(__file__), "..", "crates", "irl-deep", "tests", "fixtures", "soft")


def main():
    rng = np.random.default_rng(0)
    n = 200
    scale = 10.0 ** rng.uniform(-3, 4, n)
    q = rng.normal(size=(n, 6)) * scale[:, None]
    for i in range(0, n, 7):
        q[i, 6 - 1 - (i // 7) % 4:] = -np.inf  # one to four masked actions
    alpha = 10.0 ** rng.uniform(-3, 1, n)
    with np.errstate(invalid="ignore"):
        v = alpha * logsumexp(q / alpha[:, None], axis=1)
        pi = softmax(q / alpha[:, None], axis=1)
    r = rng.normal(size=n)
    gamma = rng.choice([0.9, 0.99, 0.99 ** 3], n)
    terminated = rng.random(n) < 0.3
    y = np.where(terminated, r, r + gamma * v)

    m = 500
    u = rng.uniform(-5, 5, m)
    mu = rng.normal(size=m)
    log_std = rng.uniform(-3, 1.5, m)
    log_prob = norm.logpdf(u, mu, np.exp(log_std)) - np.log(1.0 - np.tanh(u) ** 2)

    os.makedirs(OUT, exist_ok=True)
    masked = np.isinf(q)
    np.savez(os.path.join(OUT, "soft.npz"), q=np.where(masked, 0.0, q), masked=masked, alpha=alpha, v=v, pi=pi, r=r, gamma=gamma,
             terminated=terminated, y=y, u=u, mu=mu, log_std=log_std, log_prob=log_prob)
    print(f"soft.npz: {n} soft backups, {m} squashed log-densities")


if __name__ == "__main__":
    main()
