"""The mutation runner's own arithmetic (mutation/run.py): the sample and the score's interval."""
from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace

import pytest

RUNNER = Path(__file__).resolve().parents[1] / "mutation" / "run.py"


@pytest.fixture(scope="module")
def runner():
    spec = importlib.util.spec_from_file_location("mutation_run", RUNNER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _items(job_ids):
    # a work item as cosmic-ray gives it: a job id and the mutation's place and operator
    return [SimpleNamespace(job_id=job, mutations=[SimpleNamespace(start_pos=(10 + k // 3, 4), occurrence=k % 3,
                                                                   operator_name="core/NumberReplacer")])
            for k, job in enumerate(job_ids)]


def test_the_sample_is_the_same_mutants_whatever_the_job_ids_and_their_order(runner):
    first = _items([f"a{k}" for k in range(50)])
    second = _items([f"b{k}" for k in range(50)])  # a new session: new random ids for the same mutants
    chosen = runner.sampled_job_ids(first, 12, seed=0)
    again = runner.sampled_job_ids(list(reversed(second)), 12, seed=0)
    assert len(chosen) == 12
    assert sorted(int(j[1:]) for j in chosen) == sorted(int(j[1:]) for j in again)
    assert runner.sampled_job_ids(first, 12, seed=1) != chosen
    assert runner.sampled_job_ids(first, 80, seed=0) == {f"a{k}" for k in range(50)}


@pytest.mark.parametrize("killed,n,low,high", [
    # 90 of 100: the textbook Wilson interval, centre (p + z^2/2n)/(1 + z^2/n) = 0.8853,
    # half-width z sqrt(p(1-p)/n + z^2/4n^2)/(1 + z^2/n) = 0.0596
    (90, 100, 0.8256, 0.9448),
    (0, 10, 0.0, 0.2775),   # none killed: the interval starts at 0, not below it
    (10, 10, 0.7225, 1.0),  # all killed: it ends at 1
])
def test_wilson_interval_by_hand(runner, killed, n, low, high):
    got = runner.wilson_interval(killed, n)
    assert got == pytest.approx((low, high), abs=1e-4)
