"""Resamplers: unbiased offspring counts, variance ordering, edge cases, properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import smc

SCHEMES = {
    "multinomial": smc.multinomial_resample,
    "stratified": smc.stratified_resample,
    "systematic": smc.systematic_resample,
    "residual": smc.residual_resample,
}
W = np.array([0.5, 0.3, 0.15, 0.05, 0.0, 0.2, 0.07, 0.03])
W = W / W.sum()


def _counts(fn, weights, draws, seed=0, n=None):
    rng = np.random.default_rng(seed)
    a = np.stack([fn(weights, rng, n) for _ in range(draws)])
    return smc.offspring_counts(a, weights.shape[0])


@pytest.mark.parametrize("name", SCHEMES)
def test_expected_offspring_is_n_times_weight(name):
    draws = 4000
    counts = _counts(SCHEMES[name], W, draws)
    expected = W.shape[0] * W
    se = counts.std(axis=0, ddof=1) / np.sqrt(draws)
    z = np.abs(counts.mean(axis=0) - expected) / np.maximum(se, 1e-12)
    assert np.all(z < 4.5), z
    assert np.all(counts.sum(axis=1) == W.shape[0])
    assert np.all(counts[:, W == 0] == 0)


@pytest.mark.parametrize("name", SCHEMES)
def test_expected_offspring_with_more_draws_than_particles(name):
    counts = _counts(SCHEMES[name], W, 2000, seed=3, n=20)
    se = counts.std(axis=0, ddof=1) / np.sqrt(2000)
    z = np.abs(counts.mean(axis=0) - 20 * W) / np.maximum(se, 1e-12)
    assert np.all(z < 4.5), z
    assert np.all(counts.sum(axis=1) == 20)


def test_filterpy_example_is_unbiased_for_residual():
    # filterpy 2.0.0 gives [2.75, 1.25, 0, 0] here; the right answer is N * w
    w = np.array([0.5, 0.3, 0.15, 0.05])
    counts = _counts(smc.residual_resample, w, 4000, seed=1)
    assert np.allclose(counts.mean(axis=0), 4 * w, atol=0.04)


@pytest.mark.parametrize("name", ["stratified", "systematic", "residual"])
def test_lower_variance_than_multinomial(name):
    draws = 3000
    var_multi = _counts(SCHEMES["multinomial"], W, draws, seed=5).var(axis=0).sum()
    var = _counts(SCHEMES[name], W, draws, seed=6).var(axis=0).sum()
    theory_multi = (W.shape[0] * W * (1 - W)).sum()
    assert abs(var_multi - theory_multi) < 0.1 * theory_multi
    assert var < 0.6 * var_multi


@pytest.mark.parametrize("name", SCHEMES)
def test_degenerate_and_uniform_weights(name):
    rng = np.random.default_rng(2)
    one_hot = np.zeros(50)
    one_hot[17] = 1.0
    assert np.all(SCHEMES[name](one_hot, rng) == 17)
    uniform = np.full(64, 1 / 64)
    counts = np.bincount(SCHEMES[name](uniform, rng), minlength=64)
    if name == "multinomial":
        assert counts.sum() == 64
    else:
        assert np.all(counts == 1)  # low-variance schemes keep every particle exactly once


@pytest.mark.parametrize("name", SCHEMES)
def test_deterministic_for_a_seed_and_seeds_differ(name):
    w = np.random.default_rng(0).random(1000)
    a = SCHEMES[name](w, np.random.default_rng(42))
    b = SCHEMES[name](w, np.random.default_rng(42))
    c = SCHEMES[name](w, np.random.default_rng(43))
    assert a.dtype == np.int64 and np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("name", SCHEMES)
def test_plugin_classes_wrap_the_functions(name):
    cls = smc.RESAMPLERS[name]
    w = np.random.default_rng(1).random(30)
    assert isinstance(cls(), smc.Resampler)
    assert np.array_equal(
        cls()(w, np.random.default_rng(7)), SCHEMES[name](w, np.random.default_rng(7))
    )
    assert smc.make_resampler(name) == cls()


@pytest.mark.parametrize(
    "bad",
    [
        np.array([]),
        np.zeros(3),
        np.array([0.5, -0.1, 0.6]),
        np.array([0.5, np.nan]),
        np.array([0.5, np.inf]),
        np.ones((2, 2)),
    ],
)
@pytest.mark.parametrize("name", SCHEMES)
def test_bad_weights_raise_value_error_naming_weights(name, bad):
    with pytest.raises(ValueError, match="weights"):
        SCHEMES[name](bad, np.random.default_rng(0))


def test_unknown_resampler_name():
    with pytest.raises(ValueError, match="unknown resampler"):
        smc.make_resampler("bogus")


weights_strategy = st.lists(
    st.one_of(st.just(0.0), st.floats(1e-300, 1.0), st.floats(1e-12, 1e-6)), min_size=1, max_size=60
).filter(lambda w: sum(w) > 0)


@settings(max_examples=150, deadline=None)
@given(
    weights=weights_strategy,
    seed=st.integers(0, 2**32 - 1),
    eps=st.sampled_from([-1e-12, 0.0, 1e-12]),
    name=st.sampled_from(sorted(SCHEMES)),
)
def test_properties_on_arbitrary_weights(weights, seed, eps, name):
    w = np.asarray(weights)
    w = w / w.sum() * (1.0 + eps)  # sums to 1 only within float error
    a = SCHEMES[name](w, np.random.default_rng(seed))
    n = w.shape[0]
    assert a.shape == (n,) and a.dtype == np.int64
    assert a.min() >= 0 and a.max() < n
    counts = np.bincount(a, minlength=n)
    assert counts.sum() == n
    assert np.all(counts[w == 0] == 0)
    nw = n * w / w.sum()
    if name == "systematic":
        assert np.all(counts >= np.floor(nw) - 1e-9 - (nw % 1 > 1 - 1e-9))
        assert np.all(counts <= np.ceil(nw) + (nw % 1 < 1e-9))
    if name == "stratified":
        assert np.all(np.abs(counts - nw) < 2.0 + 1e-9)
    if name == "residual":
        assert np.all(counts >= np.floor(nw * (1 - 1e-12)))


def test_draws_rounded_to_one_go_to_the_last_particle_of_positive_weight():
    from smc import resampling as rs

    w = np.array([0.2, 0.5, 0.3, 0.0, 0.0])
    s = np.array([0.4, 0.3, 0.2, 0.1, 0.0])  # the last spacing 0: u_3 == 1.0 exactly
    a = rs._multinomial(w, s.copy(), 4, np.empty(w.size + 2))
    c = np.cumsum(w) / w.sum()
    u = np.cumsum(s)[:4] / np.cumsum(s)[4]
    want = np.searchsorted(c, u, side="right")
    want[want >= w.size] = np.searchsorted(c, 1.0, side="left")
    assert u[-1] == 1.0 and a.tolist() == want.tolist() == [1, 2, 2, 2]
    # residual: floor(4 w) = (1, 1, 1, 0) copies, 1 draw on the fractional parts (0.2, 0.8)
    # with u == 1.0: it goes to particle 1, the last of positive fractional part
    w = np.array([0.3, 0.45, 0.25, 0.0])
    scale = 4 / float(np.sum(w))
    copies, frac_total = rs._residual_counts(w, scale)
    scratch = np.empty(w.size + 1), np.empty(w.size + 1, dtype=np.int64)
    got = rs._residual(w, scale, frac_total, np.array([0.7, 0.0]), 4 - copies, 4, *scratch)
    assert copies == 3 and got.tolist() == [0, 1, 1, 2]


def test_scratch_buffers_do_not_leak_between_sizes():
    rng = np.random.default_rng(3)
    big, small = rng.random(5000), rng.random(7)
    for name, fn in sorted(SCHEMES.items()):
        fresh = [fn(w, np.random.default_rng(9)) for w in (small, big, small)]
        again = [fn(w, np.random.default_rng(9)) for w in (big, small, big)]
        assert np.array_equal(fresh[0], again[1]) and np.array_equal(fresh[2], again[1])
        assert np.array_equal(fresh[1], again[0]) and np.array_equal(again[0], again[2]), name
