"""The gaze chain: estimates converge to the generating chain; samples obey the action's states."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from services.motion.demonstrations.generator import generating_gaze_chains
from services.motion.gaze_chain import STATES_OF_ACTION, Fixation, GazeChain


@pytest.mark.parametrize("n_sequences, tolerance", [(200, 0.08), (3000, 0.025)])
def test_estimated_transition_matrix_converges_to_the_generating_one(n_sequences: int, tolerance: float) -> None:
    truth = generating_gaze_chains()["give"]
    rng = np.random.default_rng(0)
    sequences = [truth.sample(3.0, rng) for _ in range(n_sequences)]
    fitted = GazeChain(STATES_OF_ACTION["give"]).fit(sequences)
    error = np.max(np.abs(fitted.transition_matrix_ - truth.transition_matrix_))
    assert error < tolerance
    np.testing.assert_allclose(fitted.initial_distribution_, [1, 0, 0])
    # dwell times: the log-mean of complete fixations (the floor at 100 ms barely matters here)
    assert np.max(np.abs(fitted.dwell_log_mean_ - truth.dwell_log_mean_)) < 3 * tolerance


def test_placing_goes_from_object_to_final_and_stays() -> None:
    truth = generating_gaze_chains()["place"]
    rng = np.random.default_rng(1)
    for _ in range(20):
        seq = truth.sample(1.6, rng)
        assert [f.target for f in seq] == ["object", "final"]
        assert seq[-1].end_s == 1.6
    fitted = GazeChain(STATES_OF_ACTION["place"]).fit([truth.sample(1.6, rng) for _ in range(10)])
    np.testing.assert_array_equal(fitted.transition_matrix_, [[0, 1], [0, 0]])


def test_samples_cover_the_duration_without_gaps_or_repeats() -> None:
    chain = generating_gaze_chains()["give"]
    rng = np.random.default_rng(2)
    for _ in range(50):
        seq = chain.sample(2.0, rng)
        assert seq[0].start_s == 0.0 and seq[-1].end_s == 2.0
        assert all(a.end_s == b.start_s and a.target != b.target for a, b in itertools.pairwise(seq))
        assert {f.target for f in seq} <= set(STATES_OF_ACTION["give"])


def test_array_round_trip_and_bad_input() -> None:
    chain = generating_gaze_chains()["give"]
    rng = np.random.default_rng(3)
    fitted = GazeChain(STATES_OF_ACTION["give"]).fit([chain.sample(2.0, rng) for _ in range(30)])
    again = GazeChain.from_arrays(fitted.to_arrays())
    np.testing.assert_array_equal(again.transition_matrix_, fitted.transition_matrix_)
    assert again.sample(2.0, np.random.default_rng(9)) == fitted.sample(2.0, np.random.default_rng(9))
    with pytest.raises(ValueError, match="not a state of this chain"):
        GazeChain(STATES_OF_ACTION["place"]).fit([[Fixation("face", 0.0, 0.5)]])
    with pytest.raises(ValueError, match="twice in a row"):
        GazeChain(STATES_OF_ACTION["place"]).fit([[Fixation("object", 0.0, 0.5), Fixation("object", 0.5, 0.9)]])
    with pytest.raises(ValueError, match="not one of"):
        Fixation("elbow", 0.0, 1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="not after its start"):
        Fixation("face", 1.0, 1.0)
