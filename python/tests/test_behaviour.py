"""Behaviour in Python: long calls release the GIL, Ctrl-C stops them within a second with
KeyboardInterrupt and writes nothing, errors are exceptions and never a PanicException."""

import os
import select
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import irl


def test_long_calls_release_the_gil():
    mdp = irl.worlds.objectworld(size=24, horizon=40, seed=1)
    demos = irl.sample_demos(mdp, episodes=64, seed=1)
    ticks = 0
    stop = threading.Event()

    def count():
        nonlocal ticks
        while not stop.is_set():
            ticks += 1

    def learn():
        try:
            irl.learn("mce", mdp, demos, l2=0.01)
        finally:
            stop.set()

    t0 = time.perf_counter()
    worker = threading.Thread(target=learn)
    worker.start()
    count()
    worker.join()
    seconds = time.perf_counter() - t0
    # With the GIL held by the learner the counter would barely move; released, this thread
    # counts at Python speed the whole time (millions per second).
    assert seconds > 0.05
    assert ticks / seconds > 100_000, (ticks, seconds)


def readline(p, timeout):
    """The child's next stdout line, or "" after `timeout` seconds (then the child is killed),
    so that a lost signal fails the test instead of hanging it."""
    ready, _, _ = select.select([p.stdout], [], [], timeout)
    if not ready:
        p.kill()
        return ""
    return p.stdout.readline().strip()


def test_ctrl_c_stops_train_within_a_second(tmp_path):
    script = textwrap.dedent(
        """
        import signal, sys, time, irl
        signal.signal(signal.SIGINT, signal.default_int_handler)  # even if started with it ignored
        print("start", flush=True)
        t = time.perf_counter()
        try:
            irl.train("ppo", "CartPole-v1", 50_000_000, seed=0)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(0)
        print("finished", flush=True)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert readline(p, 60) == "start"
    time.sleep(1.5)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    line = readline(p, 10)
    took = time.perf_counter() - sent
    p.wait(timeout=10)
    assert line == "interrupted" and p.returncode == 0
    assert took < 1.0, took


def test_ctrl_c_stops_tabular_learners():
    script = textwrap.dedent(
        """
        import signal, sys, irl
        signal.signal(signal.SIGINT, signal.default_int_handler)  # even if started with it ignored
        mdp = irl.worlds.objectworld(size=48, horizon=80, seed=1)
        demos = irl.sample_demos(mdp, episodes=64, seed=1)
        print("start", flush=True)
        try:
            irl.learn("deep-maxent", mdp, demos, max_iters=100000, tol=1e-12)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert readline(p, 60) == "start"
    time.sleep(1.0)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    line = readline(p, 10)
    assert line == "interrupted"
    assert time.perf_counter() - sent < 1.0
    p.wait(timeout=10)


@pytest.mark.parametrize(
    "call, error",
    [
        (lambda: irl.train("ppo", "CartPole-v1", 0), "steps"),
        (lambda: irl.train("ppo", "CartPole-v1", 10, n_steps=0), "n_steps"),
        (lambda: irl.train("ppo", "CartPole-v1", 10, hidden=[0]), "hidden"),
        (lambda: irl.train("ppo", "CartPole-v1", 10, learning_rate=float("nan")), "learning_rate"),
        (lambda: irl.train("sac", "CartPole-v1", 10), "ppo or trpo"),
        (lambda: irl.train("ppo", "CartPole-v1", 10, reward="constant:x"), "constant"),
        (lambda: irl.gym.make("Nope-v0"), "unknown environment"),
        (lambda: irl.gym.make_vec("CartPole-v1", 0), "at least one"),
        (lambda: irl.worlds.random(size=0), "size"),
        (lambda: irl.plan(irl.worlds.gridworld(size=3, horizon=2), np.zeros(9), horizon=0), "horizon"),
        (lambda: irl.plan(irl.worlds.gridworld(size=3, horizon=2), np.zeros(9), discount=2.0), "discount"),
        (lambda: irl.learn("mce", irl.worlds.gridworld(size=3, horizon=2), irl.Trajectories([np.array([0, 9, 1])], [np.array([0, 1])])), "9"),
        (lambda: irl.Trajectories.load(__file__), "test_behaviour.py: not a numpy .npz archive"),
    ],
)
def test_bad_input_is_value_error(call, error):
    import irl.gym  # noqa: F401

    with pytest.raises(ValueError, match=error):
        call()
