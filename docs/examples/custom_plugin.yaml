# Tutorial 4: an experiment naming a user's plug-in by import path (module:Object).
# The module must be importable: run from its folder with PYTHONPATH=. (or install it).
#   PYTHONPATH=docs/examples handsmc run docs/examples/custom_plugin.yaml --out runs/plugin
name: custom_plugin
object: {kind: hand, hand_length: 160}
sequence:
  source: trajectory
  path: package://hand/data/trajectories/s7_screwdriver_t2.csv
  n_frames: 60
seeds: [0]
methods:
  - name: student_t
    state_space: config
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    proposal: {name: "my_plugins:StudentTProposal", params: {df: 3.0, scale_deg: 3.0}}
    likelihood: edge_silhouette
    weighting: marginal
    n_particles: 200
  - name: condensation_kd
    state_space: config
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    likelihood: edge_silhouette
    n_particles: 1000
    ess_threshold: 1.0
