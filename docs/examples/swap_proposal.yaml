# Tutorial 1 as an experiment file: the two trackers of docs/examples/swap_proposal.py.
#   handsmc run docs/examples/swap_proposal.yaml --out runs/swap_proposal
name: swap_proposal
description: CONDENSATION against the manifold importance sampler in the k-D configuration space.
object: {kind: hand, hand_length: 160}
motion_model: {source: shipped}
sequence:
  source: trajectory
  path: package://hand/data/trajectories/s6_harness_tied_t1.csv
  n_frames: 90
  render: {width: 320, height: 240, drift_px: 0.0, clutter: 40, noise: 3.0, seed: 0}
seeds: [0]
methods:
  - name: condensation_kd
    state_space: config
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    proposal: bootstrap
    likelihood: edge_silhouette
    weighting: standard
    n_particles: 1000
    ess_threshold: 1.0
  - name: manifold_is
    state_space: config
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    proposal: {name: manifold, params: {sigma: 0.1, sigma_deg: 2.0, sigma_translation_px: 2.0}}
    likelihood: edge_silhouette
    weighting: marginal
    n_particles: 100
    ess_threshold: 0.5
