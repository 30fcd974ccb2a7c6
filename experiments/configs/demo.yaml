# `handsmc demo`: the paper's comparison (experiments/configs/paper_comparison.yaml) and the
# recommended tracker (experiments/configs/robust_tracking.yaml) on one shipped test-subject
# recording (300 frames, 10 s at 30 Hz) with the shipped configuration-space model (the
# recommended tracker: the shipped 12-D one), sized to finish in a few minutes on 2 cores.
name: demo
description: >
  The paper's comparison and the recommended tracker (tempered SMC with the natural-motion
  model as a soft prior and heavy-tailed dynamics; experiments/configs/robust_tracking.yaml)
  on one real test-subject recording (subject 6, tying a wire harness; 300 frames at 30 Hz),
  one seed. To fit in a few minutes on 2 cores, every
  method's N is 5x smaller than in the paper (random search and CONDENSATION 20-D: 1000
  instead of 5000, CONDENSATION k-D: 600 instead of 3000) except the manifold sampler's
  (100, as in the paper), and frames are rendered without anti-aliasing. The full
  comparison: benchmarks/paper_comparison.py.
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
    supersample: 1
    seed: 0
seeds: [0]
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
  - name: random_search_20d
    state_space: joint
    prior: {name: random_search, params: {joint_sigma: 5.0, sigma_translation_px: 3.0}}
    proposal: bootstrap
    likelihood: edge_silhouette
    weighting: standard
    n_particles: 1000
    ess_threshold: 1.0
  - name: random_search_kd
    state_space: config
    prior: {name: random_search, params: {joint_sigma: 5.0, sigma_translation_px: 3.0}}
    proposal: bootstrap
    likelihood: edge_silhouette
    weighting: standard
    n_particles: 1000
    ess_threshold: 1.0
  - name: condensation_20d
    state_space: joint
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    proposal: bootstrap
    likelihood: edge_silhouette
    weighting: standard
    n_particles: 1000
    ess_threshold: 1.0
  - name: condensation_kd
    state_space: config
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    proposal: bootstrap
    likelihood: edge_silhouette
    weighting: standard
    n_particles: 600
    ess_threshold: 1.0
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
  - name: recommended
    state_space: config
    motion_model: {name: k12}
    prior: {name: heavy_tailed, params: {sigma_deg: 5.0, tail_prob: 0.1, tail_scale: 4.0}}
    proposal:
      name: manifold
      params: {anchor: parent, sigma: 0.2, sigma_deg: 4.0, sigma_translation_px: 2.0,
               defensive_fraction: 0.3, defensive_sigma_deg: 5.0}
    likelihood:
      name: edge_silhouette
      params: {natural_prior: 4.0, natural_prior_adapt: 0.5, natural_prior_adapt_within: 1.0,
               temperature: 4.0, edge: {exclusion: 3}, silhouette: {rasterise: true}}
    update: {name: tempered, params: {target_ess: 0.5, n_moves: 2, max_stages: 4}}
    n_particles: 300
    ess_threshold: 1.0
output: {plots: true, animation: true, animation_frames: 100}
