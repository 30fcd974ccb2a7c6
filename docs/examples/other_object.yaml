# Tutorial 2 as an experiment file: track the shipped 2-D human figure.
# figure_motion.csv (a header of the figure's 9 joint names, degrees, one row per frame)
# sits next to this file (docs/examples/other_object.py writes the same motion). Relative
# paths resolve against this file's folder, so from the repository root:
#   handsmc run docs/examples/other_object.yaml --out runs/figure
name: figure2d_tracking
description: CONDENSATION on the planar human figure of hand/specs/figure2d.yaml.
object: {kind: spec, path: package://hand/specs/figure2d.yaml}
sequence:
  source: trajectory
  path: figure_motion.csv
  render: {width: 320, height: 240, drift_px: 1.0, max_offset_px: 10.0, clutter: 30, seed: 0}
seeds: [0, 1]
methods:
  - name: condensation
    state_space: joint
    prior: {name: gaussian_ax, params: {sigma_deg: 4.0, sigma_translation_px: 2.0}}
    proposal: bootstrap
    likelihood: edge_silhouette
    weighting: standard
    n_particles: 500
    ess_threshold: 1.0
  - name: random_search_marginal
    state_space: joint
    prior: {name: gaussian_ax, params: {sigma_deg: 4.0, sigma_translation_px: 2.0}}
    proposal: {name: random_search, params: {joint_sigma: 6.0, sigma_translation_px: 3.0}}
    likelihood: edge_silhouette
    weighting: marginal
    n_particles: 200
    ess_threshold: 0.5
