"""Every proposal x weighting x resampler x ESS threshold matches the Kalman filter.

Each case runs the filter over many seeds (fixed, so the test is deterministic) and checks
(a) the evidence estimate is unbiased: mean of exp(log Zhat - log Z) within 3 standard errors
of 1; (b) the filtered means are unbiased: every (frame, dimension) mean error within 5
standard errors of 0; (c) they are accurate: mean squared error at most 9 times the Monte
Carlo variance ``P / ESS`` (RMS error <= 3 MC standard errors).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import smc
from tests.smc.models import compare_to_kalman, model_1d, model_4d

MODELS = {"1d": model_1d(), "4d": model_4d()}
PROPOSALS = ("bootstrap", "random_walk")
WEIGHTINGS = ("standard", "marginal")
RESAMPLERS = ("multinomial", "stratified", "systematic", "residual")
THRESHOLDS = (0.0, 0.5, 1.0)

# A quick subset that still uses every option at least once in each model.
FAST = {
    ("1d", "bootstrap", "standard", "systematic", 0.5),
    ("1d", "random_walk", "marginal", "multinomial", 1.0),
    ("1d", "bootstrap", "marginal", "residual", 0.0),
    ("1d", "random_walk", "standard", "stratified", 0.5),
    ("4d", "random_walk", "standard", "residual", 1.0),
    ("4d", "bootstrap", "marginal", "stratified", 0.5),
    ("4d", "random_walk", "marginal", "systematic", 0.0),
    ("4d", "bootstrap", "standard", "multinomial", 0.5),
}


def _cases() -> list:
    out = []
    for case in itertools.product(MODELS, PROPOSALS, WEIGHTINGS, RESAMPLERS, THRESHOLDS):
        marks = () if case in FAST else (pytest.mark.slow,)
        out.append(pytest.param(*case, marks=marks, id="-".join(map(str, case))))
    return out


@pytest.mark.parametrize("model,proposal,weighting,resampler,threshold", _cases())
def test_matches_kalman(model, proposal, weighting, resampler, threshold):
    # never resampling degenerates the weights, so that case uses a short horizon
    n_frames = 3 if threshold == 0.0 else 6
    c = compare_to_kalman(
        MODELS[model],
        proposal,
        weighting,
        resampler,
        threshold,
        n_particles=100,
        n_frames=n_frames,
        seeds=range(50),
    )
    assert abs(c.evidence_ratio_mean - 1.0) < 3.0 * c.evidence_ratio_se, c
    assert c.bias_z_max < 5.0, c
    assert c.scaled_mse < 9.0, c
    if threshold == 1.0:
        assert c.resample_fraction == 1.0
    if threshold == 0.0:
        assert c.resample_fraction == 0.0


def test_evidence_check_detects_the_classic_increment_bug():
    """The oracle test has power: the common wrong increment (an unweighted mean of the
    incremental weights even when the carried weights are not uniform) fails it."""
    m = MODELS["1d"]
    z = m.observations[:10]
    exact = smc.kalman_filter(m.initial, m.prior, m.likelihood, z).log_evidence
    good, bad = [], []
    for seed in range(50):
        pf = smc.ParticleFilter(
            initial=m.initial,
            prior=m.prior,
            likelihood=m.likelihood,
            n_particles=100,
            ess_threshold=0.0,
            seed=seed,
        )
        prev = {"lw": None}
        wrong = []

        def record(t, ps, diag, prev=prev, wrong=wrong):
            if prev["lw"] is None:
                wrong.append(diag.log_evidence_increment)
            else:
                # bootstrap, no resampling: new lw = old lw + loglik - increment
                log_lik = ps.log_weights - prev["lw"] + diag.log_evidence_increment
                wrong.append(float(smc.log_sum_exp(log_lik)) - np.log(ps.n_particles))
            prev["lw"] = ps.log_weights

        res = pf.run(z, callback=record)
        good.append(np.exp(res.log_evidence - exact))
        bad.append(np.exp(sum(wrong) - exact))
    for ratios, ok in ((np.array(good), True), (np.array(bad), False)):
        se = ratios.std(ddof=1) / np.sqrt(ratios.size)
        assert bool(abs(ratios.mean() - 1.0) < 3.0 * se) is ok
