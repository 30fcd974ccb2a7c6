# The comparison of Wu, Lin & Huang (ICCV 2001), section 5, on real recorded motion.
#
# Five trackers on the same rendered sequences: random search and CONDENSATION, each in the
# 20-D joint-angle space and in the learned k-D configuration space, against the paper's
# manifold importance sampler with 100 hypotheses. Small global translations (a bounded
# random walk of ~1 px per frame), mild clutter and sensor noise.
#
# `handsmc run paper_comparison` tracks the shipped test-subject excerpt below. The full
# comparison runs every test-subject recording (subjects 6 and 7, exported from the shared
# CyberGlove data with `handsmc export-trajectories`) as a sweep over sequence.path:
#     python benchmarks/paper_comparison.py          (exports, sweeps, writes docs/results.md)
# or by hand:
#     handsmc sweep paper_comparison --grid sequence.path=a.csv,b.csv,...
name: paper_comparison
description: >
  Random search and CONDENSATION in 20-D joint space and in the k-D configuration space
  against the manifold importance sampler (marginal weights, N = 100), on real test-subject
  motion rendered with small global translations.
object: {kind: hand, hand_length: 160}
motion_model: {source: shipped}
sequence:
  source: trajectory
  path: package://hand/data/trajectories/s6_harness_tied_t1.csv
  render:
    width: 320
    height: 240
    drift_px: 1.0
    max_offset_px: 15.0
    clutter: 40
    noise: 3.0
    seed: 0
seeds: [0, 1, 2]
metrics: {lost_fraction: 0.1, lost_run: 10}
# Every method's likelihood is `edge_silhouette` at its defaults (hand/tracking/edge.py and
# hand/tracking/silhouette.py): the
# edge term as a likelihood ratio against Poisson clutter (form: ratio, detection 0.9, the
# clutter density estimated per frame from its edge pixels, clutter: auto) plus the
# per-pixel symmetric difference with the segmented silhouette (mode: pixels, pixel_cost
# 0.05 nats per pixel). The paper's own forms stay available, e.g.
#   --set 'methods.*.likelihood.params.edge.form=paper'
#   --set 'methods.*.likelihood.params.silhouette.mode=area'
# (benchmarks/likelihood_diagnostics.py compares them).
methods:
  # The paper's first baseline: 5000 hypotheses around the previous estimate, 5 deg per
  # joint, each weighted by its likelihood alone (prior = the search Gaussian, proposal =
  # prior, so p/q = 1).
  - name: random_search_20d
    state_space: joint
    prior: {name: random_search, params: {joint_sigma: 5.0, sigma_translation_px: 3.0}}
    proposal: bootstrap
    likelihood: edge_silhouette
    weighting: standard
    n_particles: 5000
    ess_threshold: 1.0
  - name: random_search_kd
    state_space: config
    prior: {name: random_search, params: {joint_sigma: 5.0, sigma_translation_px: 3.0}}
    proposal: bootstrap
    likelihood: edge_silhouette
    weighting: standard
    n_particles: 5000
    ess_threshold: 1.0
  # CONDENSATION: the bootstrap filter with the random-walk dynamics, resampling every frame.
  - name: condensation_20d
    state_space: joint
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    proposal: bootstrap
    likelihood: edge_silhouette
    weighting: standard
    n_particles: 5000
    ess_threshold: 1.0
  - name: condensation_kd
    state_space: config
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    proposal: bootstrap
    likelihood: edge_silhouette
    weighting: standard
    n_particles: 3000
    ess_threshold: 1.0
  # The paper's sampler: hypotheses along the manifolds between basis configurations,
  # weighted by the marginal (mixture) weights of eq. 9, done right.
  - name: manifold_is
    state_space: config
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    proposal:
      name: manifold
      params: {sigma: 0.1, sigma_deg: 2.0, sigma_translation_px: 2.0, defensive_fraction: 0.05}
    likelihood: edge_silhouette
    weighting: marginal
    n_particles: 100
    ess_threshold: 0.5
output: {plots: true, animation: true, animation_frames: 100}
