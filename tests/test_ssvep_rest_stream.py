"""Rest statistics on a stream of windows: the first fit, refitting, and combining decoders."""

from __future__ import annotations

import numpy as np
import pytest

from services.ssvep.normalization import CombinedRest, RestNormalizer, StreamingRest


def _scores(rng: np.random.Generator, n: int, scale: float = 1.0) -> np.ndarray:
    return rng.normal(0.3, 0.05 * scale, size=(n, 4))


def test_first_fit_is_the_rest_normaliser_of_the_calibration_windows() -> None:
    rng = np.random.default_rng(0)
    rest, later = _scores(rng, 40), _scores(rng, 10)
    stream = StreamingRest(n_initial=40)
    assert all(stream.push(row) is None for row in rest)
    expected = RestNormalizer().fit(rest).transform(later)
    got = np.array([stream.push(row) for row in later])
    np.testing.assert_allclose(got, expected)
    assert stream.refits == 0


def test_refitting_follows_a_background_that_changes() -> None:
    rng = np.random.default_rng(1)
    fixed, refit = StreamingRest(40), StreamingRest(40, refit_every=10, history=80)
    for row in _scores(rng, 40):
        fixed.push(row), refit.push(row)
    louder = _scores(rng, 200, scale=3.0)  # the background got three times as variable
    z_fixed = np.array([fixed.push(row) for row in louder])
    z_refit = np.array([refit.push(row) for row in louder])
    # the fixed fit sees a three times wider spread for ever; the refitted one returns to unit spread
    assert 2.0 < np.std(z_fixed[-80:]) < 4.5
    assert 0.7 < np.std(z_refit[-80:]) < 1.4
    assert refit.refits == 20


def test_two_identical_parts_combine_to_the_same_z_scores_as_one() -> None:
    rng = np.random.default_rng(2)
    rows = _scores(rng, 120)
    one, two = CombinedRest(1, 40), CombinedRest(2, 40)
    z1 = [one.push([r]) for r in rows]
    z2 = [two.push([r, r]) for r in rows]
    assert z1[39] is None and z2[39] is None and one.calibrated and two.calibrated
    np.testing.assert_allclose(np.array(z2[40:]), np.array(z1[40:]), atol=1e-9)


def test_a_second_part_that_agrees_raises_the_combined_evidence() -> None:
    """Two independent decoders both seeing the class: the combined z exceeds either alone."""
    rng = np.random.default_rng(3)
    combined, alone = CombinedRest(2, 200), CombinedRest(1, 200)
    for _ in range(200):
        a, b = _scores(rng, 1)[0], _scores(rng, 1)[0]
        combined.push([a, b]), alone.push([a])
    signal = np.array([0.3 + 4 * 0.05, 0.3, 0.3, 0.3])  # 4 sd above rest in class 0, in both parts
    z_alone = alone.push([signal])
    z_both = combined.push([signal, signal])
    assert z_alone is not None and z_both is not None
    assert z_both[0] > 1.2 * z_alone[0]


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="n_initial"):
        StreamingRest(0)
    with pytest.raises(ValueError, match="history"):
        StreamingRest(40, refit_every=5, history=10)
    with pytest.raises(ValueError, match="2 parts"):
        CombinedRest(2, 20).push([np.zeros(4)])
