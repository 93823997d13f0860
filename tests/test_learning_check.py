"""srbm.bench.learning_check: the two noise estimates and their verdicts on curves with known noise."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from srbm.bench.learning_check import main


def _write(path, lengths):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["iteration", "env_steps", "mean_episode_length", "mean_return", "steps_per_s", "wall_time_s"])
        for k, v in enumerate(lengths, 1):
            w.writerow([k, 51200 * k, v, 0.7 * v, 500, 100 * k])
    return str(path)


def _walk(rng, n, step):
    return np.cumsum(rng.normal(0.0, step, n))


@pytest.mark.parametrize("offset, agrees", [(0.0, True), (6.0, False)])
def test_a_wandering_curve_is_judged_by_its_replicates(tmp_path, offset, agrees):
    """Two runs of one algorithm whose curves wander (a random walk on a rising trend): the
    jitter estimate sees only the small iteration-to-iteration noise; replicates of the same code
    forked from a shared point show the wander. A real offset of 6 steps exceeds both."""
    rng = np.random.default_rng(4)
    trend = np.linspace(24, 31, 20)
    fork = 8

    def forked(x):       # the same curve up to the fork, an independent wander after it
        y = x.copy()
        y[fork:] = x[fork - 1] + (trend[fork:] - trend[fork - 1]) + _walk(rng, 20 - fork, 0.3)
        return y

    a = trend + _walk(rng, 20, 0.3)
    b = forked(a)
    b[fork:] += offset
    args = [_write(tmp_path / "a.csv", a), _write(tmp_path / "b.csv", b)]
    for k in range(3):                   # three same-code pairs, each forked at the same iteration
        rep_x = trend + _walk(rng, 20, 0.3)
        args += ["--replicate", _write(tmp_path / f"x{k}.csv", rep_x), _write(tmp_path / f"y{k}.csv", forked(rep_x))]
    result = main([*args, "--json", str(tmp_path / "r.json"), "--out", str(tmp_path / "r.png")])
    length = result["mean_episode_length"]
    rep = length["replicates"]
    assert len(rep["differences"]) == 3 * (20 - fork)      # only the iterations after each fork
    assert rep["spread"] > length["noise_std"]              # the wander is larger than the jitter
    assert rep["agree"] is agrees
    if not agrees:
        assert not length["agree"]
    assert (tmp_path / "r.png").stat().st_size > 10_000


def test_without_replicates_only_the_jitter_verdict(tmp_path):
    rng = np.random.default_rng(0)
    curve = np.linspace(24, 31, 12) + rng.normal(0, 0.1, 12)
    a = _write(tmp_path / "a.csv", curve)
    b = _write(tmp_path / "b.csv", curve + rng.normal(0, 0.1, 12))
    result = main([a, b])
    assert "replicates" not in result["mean_episode_length"] and result["mean_episode_length"]["agree"]
