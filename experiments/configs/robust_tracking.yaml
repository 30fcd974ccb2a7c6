# Tracking that holds on real motion (issue 10): the paper's five methods as faithful
# baselines, and trackers built on three changes, each measured in docs/results.md:
#   * the natural-motion model as a *soft* prior over the joint angles (natural_prior: the
#     probabilistic-PCA Gaussian of the shipped model, hand/tracking/natural_prior.py): it guides the
#     search without confining it to the learned subspace, and resolves the cardboard
#     model's ambiguities (a finger folded back past 90 degrees projects much like a slightly
#     bent one) in favour of natural hands;
#   * heavy-tailed dynamics (prior: heavy_tailed, hand.tracking.priors.ScaleMixturePrior): each joint
#     moves ~3 degrees a frame, and one in ten jumps ~12 (real motion is fast in bursts:
#     95th percentile 3.4 degrees, maximum 26);
#   * how particles meet the observation (update: smc.TemperedUpdate, PartitionedUpdate,
#     AnnealedUpdate);
#   * (recommended, manifold_parallel) the silhouette term measured on the image's pixels
#     (silhouette: {rasterise: true}): by quadrature a finger folded over the palm was
#     counted twice, and paid for it, so the image terms preferred such poses to the truth.
# The comparison: python benchmarks/robust_tracking.py --workers 2 (8 test recordings,
# 3 seeds, full length up to 300 frames); the budget is likelihood evaluations per frame.
name: robust_tracking
description: >
  The paper's five methods against tempered, partitioned and annealed trackers with the
  natural-motion model as a soft prior and heavy-tailed dynamics, on real test-subject
  motion rendered with small global translations; `recommended` is the best tracker at no
  more than 3000 likelihood evaluations per frame.
object: {kind: hand, hand_length: 160}
motion_model: {source: shipped}
sequence:
  source: trajectory
  path: package://hand/data/trajectories/s6_harness_tied_t1.csv
  n_frames: 300
  render:
    width: 320
    height: 240
    drift_px: 1.0
    max_offset_px: 15.0
    clutter: 40
    noise: 3.0
    supersample: 1
    seed: 0
seeds: [0, 1, 2]
metrics: {lost_fraction: 0.1, lost_run: 10}
methods:
  # ---- the paper's comparison, unchanged (experiments/configs/paper_comparison.yaml)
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
    state_space: configuration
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
    state_space: configuration
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    proposal: bootstrap
    likelihood: edge_silhouette
    weighting: standard
    n_particles: 3000
    ess_threshold: 1.0
  # The paper's sampler: hypotheses along the manifolds between basis configurations,
  # weighted by the marginal (mixture) weights of eq. 9, done right.
  - name: manifold_is
    state_space: configuration
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    proposal:
      name: manifold
      params: {sigma: 0.1, sigma_deg: 2.0, sigma_translation_px: 2.0, defensive_fraction: 0.05}
    likelihood: edge_silhouette
    weighting: marginal
    n_particles: 100
    ess_threshold: 0.5
  # ---- the recommended tracker: the best measured at <= 3000 likelihood evaluations per
  # frame in docs/results.md (the settings of tempered_kd, which was best in the first run),
  # in the 12-D configuration space of the shipped k12 model: the test subjects' harness
  # hands lie 7.5-10.1 degrees RMS off the 8-D space and 1.3-1.9 off the 12-D one. The
  # edge term follows the exclusion principle in 3-px cells (one image edge explains one
  # sample point of a hypothesis): without it the image terms preferred the wrong pose in
  # most lost runs (docs/results.md); cells of 1, 2 and 3 px, prior weights 2-4 and
  # temperatures 3-4 were measured, and 3 px with weight 4 and T = 4 tracked most. The
  # soft prior adapts to the tracked hand (natural_prior_adapt: a hierarchical prior whose
  # centre is learned online, hand/tracking/adaptive_prior.py): other people's hands sit
  # far from the training mean, and the shared prior pulled subject 7's towards it until
  # the track was lost. Between-hand variance 0.5 C, within-hand C: the prior moves to the
  # hand's mean and is never sharper than the shared one (splitting C instead, 0.4 / 0.6,
  # also held all 24 pilot runs, but its sharper prior outweighed an image that preferred
  # the truth where a hand changed posture; docs/results.md). The random walk moves 5
  # degrees a frame (one in ten steps 20) rather than 3: fingertips 0.7-0.9 px closer on
  # three sets of recordings (0.2 on a fourth); as many runs lost (7 of 68 either way, over these
  # eight recordings, 16 others and six more seeds of two; docs/results.md). Its hypotheses
  # come from the paper's manifold proposal in the form that steps parallel to the nearest
  # manifold from the parent (anchor: parent; 30 % plain random-walk children), not from
  # the dynamics: pilot runs held 24 of 24 on these recordings against 23 of 24, and 93.3 %
  # of the frames of the 28 held-out recordings against 90.1 % (10 and 11 of 56 runs lost;
  # docs/results.md). The same tracker with the dynamics as its proposal is
  # recommended_bootstrap.
  - name: recommended
    state_space: configuration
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
  # the same with the dynamics as the proposal (the recommended tracker until the manifold
  # proposal above)
  - name: recommended_bootstrap
    state_space: configuration
    motion_model: {name: k12}
    prior: {name: heavy_tailed, params: {sigma_deg: 5.0, tail_prob: 0.1, tail_scale: 4.0}}
    likelihood:
      name: edge_silhouette
      params: {natural_prior: 4.0, natural_prior_adapt: 0.5, natural_prior_adapt_within: 1.0,
               temperature: 4.0, edge: {exclusion: 3}}
    update: {name: tempered, params: {target_ess: 0.5, n_moves: 2, max_stages: 4}}
    n_particles: 300
    ess_threshold: 1.0
  # the same with the shared prior throughout and the 3-degree walk (the recommended tracker
  # until adaptation)
  - name: recommended_shared_prior
    state_space: configuration
    motion_model: {name: k12}
    prior: {name: heavy_tailed, params: {sigma_deg: 3.0, tail_prob: 0.1, tail_scale: 4.0}}
    likelihood:
      name: edge_silhouette
      params: {natural_prior: 4.0, temperature: 4.0, edge: {exclusion: 3}}
    update: {name: tempered, params: {target_ess: 0.5, n_moves: 2, max_stages: 4}}
    n_particles: 300
    ess_threshold: 1.0
  # ... and without the exclusion principle (the recommended tracker until it was added)
  - name: recommended_no_exclusion
    state_space: configuration
    motion_model: {name: k12}
    prior: {name: heavy_tailed, params: {sigma_deg: 3.0, tail_prob: 0.1, tail_scale: 4.0}}
    likelihood: {name: edge_silhouette, params: {natural_prior: 4.0, temperature: 4.0}}
    update: {name: tempered, params: {target_ess: 0.5, n_moves: 2, max_stages: 4}}
    n_particles: 300
    ess_threshold: 1.0
  # ---- the same soft prior and dynamics with the other updates
  - name: condensation_20d_natural
    state_space: joint
    prior: {name: heavy_tailed, params: {sigma_deg: 3.0, tail_prob: 0.1, tail_scale: 4.0}}
    likelihood: {name: edge_silhouette, params: {natural_prior: 1.0}}
    n_particles: 2000
    ess_threshold: 1.0
  - name: tempered_20d
    state_space: joint
    prior: {name: heavy_tailed, params: {sigma_deg: 3.0, tail_prob: 0.1, tail_scale: 4.0}}
    likelihood: {name: edge_silhouette, params: {natural_prior: 1.0}}
    update: {name: tempered, params: {target_ess: 0.5, n_moves: 2, max_stages: 6}}
    n_particles: 150
    ess_threshold: 1.0
  # its soft prior is the k12 model's Gaussian (wider off the 8-D synergies: the test
  # subjects' harness hands lie 7.5-10.1 deg off the 8-D space, 1.3-1.9 off the 12-D one)
  - name: partitioned_20d
    state_space: joint
    motion_model: {name: k12}
    prior: {name: heavy_tailed, params: {sigma_deg: 3.0, tail_prob: 0.1, tail_scale: 4.0}}
    likelihood: {name: edge_silhouette, params: {natural_prior: 1.0}}
    update: {name: partitioned, params: {partitions: branches}}
    n_particles: 300
    ess_threshold: 1.0
  - name: annealed_20d
    state_space: joint
    prior: {name: heavy_tailed, params: {sigma_deg: 3.0, tail_prob: 0.1, tail_scale: 4.0}}
    likelihood: {name: edge_silhouette, params: {natural_prior: 1.0}}
    update: {name: annealed, params: {layers: 10, survival: 0.5, partitions: branches}}
    n_particles: 250
    ess_threshold: 1.0
  - name: tempered_kd
    state_space: configuration
    prior: {name: heavy_tailed, params: {sigma_deg: 3.0, tail_prob: 0.1, tail_scale: 4.0}}
    likelihood: {name: edge_silhouette, params: {natural_prior: 4.0, temperature: 4.0}}
    update: {name: tempered, params: {target_ess: 0.5, n_moves: 2, max_stages: 4}}
    n_particles: 300
    ess_threshold: 1.0
  # ---- the paper's manifold proposal with the soft prior and heavy-tailed dynamics
  - name: manifold_tempered
    state_space: configuration
    prior: {name: heavy_tailed, params: {sigma_deg: 3.0, tail_prob: 0.1, tail_scale: 4.0}}
    proposal:
      name: manifold
      params: {sigma: 0.1, sigma_deg: 2.0, sigma_translation_px: 2.0, defensive_fraction: 0.2}
    likelihood: {name: edge_silhouette, params: {natural_prior: 4.0, temperature: 4.0}}
    update: {name: tempered, params: {target_ess: 0.5, n_moves: 2, max_stages: 3}}
    n_particles: 150
    ess_threshold: 1.0
  - name: manifold_natural
    state_space: configuration
    prior: {name: heavy_tailed, params: {sigma_deg: 3.0, tail_prob: 0.1, tail_scale: 4.0}}
    proposal:
      name: manifold
      params: {sigma: 0.1, sigma_deg: 2.0, sigma_translation_px: 2.0, defensive_fraction: 0.2}
    likelihood: {name: edge_silhouette, params: {natural_prior: 4.0, temperature: 4.0}}
    n_particles: 800
    ess_threshold: 1.0
  # The paper's manifold proposal with `recommended`'s prior, dynamics and update at <= 1000
  # evaluations a frame (140 particles, up to 3 stages of 2 moves), its walk starting at the
  # parent and stepping parallel to the nearest manifold (anchor: parent) rather than
  # snapping onto it: the test subjects' hands lie off the manifolds, and children snapped
  # onto them are far from their parents, so the dynamics' weights discard them (snapped,
  # the same tracker lost 11 of 24 runs with 20 % defensive children; docs/results.md).
  - name: manifold_parallel
    state_space: configuration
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
    update: {name: tempered, params: {target_ess: 0.5, n_moves: 2, max_stages: 3}}
    n_particles: 140
    ess_threshold: 1.0
output: {plots: true, animation: true}
