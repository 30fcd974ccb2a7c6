# Real camera frames: the 300 frames of ../shared/data/real_video/ge2019_realworld (a real
# hand before a cluttered, partly skin-coloured background, with 2-D keypoint truth; a
# non-commercial licence, so the frames are not shipped: point sequence.path at them, e.g.
#   handsmc run experiments/configs/real_video.yaml --out runs/real \
#     --set sequence.path=../shared/data/real_video/ge2019_realworld
# benchmarks/real_video.py runs it and writes docs/results.md's real-video section).
#
# The tracker starts from the first frame's keypoints (init: keypoints fits the hand's
# length, breadth, side, similarity pose and joint angles); the skin colour is learned from
# that frame (segmentation: learned) and only edges near the skin are kept (edge_band), so
# the background's texture is ignored. Real motion here is fast (a tenth of the hand length
# per frame at the median) and rotates the hand in the image: the dynamics are
# heavy-tailed (the fused tracker's wide, with resets of each finger to the natural-motion
# model). Every method refuses hands outside the joint limits (joint_limits: true): seen
# along the camera axis a finger bent backwards projects like one bent forwards, and without
# it the fused tracker's joint angles left the limits in 99.9 % of the frames (up to 517
# degrees off) while its keypoints stayed on the hand.
#   * edges: the paper's observation model (edges + silhouette) alone; edges_recovery adds
#     ICONDENSATION from the silhouette (no detector);
#   * fused: the same, fused with MediaPipe Hands' keypoints (sequence.detector, an extra:
#     pip install "handsmc[detector]"; skipped with a note where it is not installed)
#     through a keypoint likelihood and a detector-driven proposal (ICONDENSATION).
name: real_video
object: {kind: hand, handedness: auto}
motion_model: {source: shipped}
# --8<-- [start:sequence]
sequence:
  source: frames
  path: ../../../shared/data/real_video/ge2019_realworld
  init: keypoints
  detector: {name: mediapipe}
  observation:
    segmentation: learned
    largest_region: true
    edge_band: 6
    edge_channels: grey
    edge_sigma: 2.0
    low_threshold: 0.04
    high_threshold: 0.1
    morph_radius: 2
# --8<-- [end:sequence]
seeds: [0, 1, 2]
metrics: {lost_fraction: 0.1, lost_run: 10}
methods:
  # the paper's observation model alone; the best of the settings measured (docs/results.md)
  - name: edges
    state_space: joint
    pose: similarity
    prior:
      name: heavy_tailed
      params: {sigma_deg: 3.0, tail_prob: 0.1, tail_scale: 4.0, sigma_translation_px: 6.0,
               sigma_rotation_rad: 0.06, sigma_log_scale: 0.02}
    likelihood:
      name: edge_silhouette
      params: {temperature: 4.0, natural_prior: 4.0, joint_limits: true}
    update: {name: tempered, params: {target_ess: 0.5, n_moves: 2, max_stages: 4}}
    n_particles: 300
    ess_threshold: 1.0
  # the same, with ICONDENSATION recovery from the image alone: a tenth of the particles
  # from the silhouette's moments (pose) and the basis configurations (posture)
  - name: edges_recovery
    state_space: joint
    pose: similarity
    prior:
      name: heavy_tailed
      params: {sigma_deg: 3.0, tail_prob: 0.1, tail_scale: 4.0, sigma_translation_px: 6.0,
               sigma_rotation_rad: 0.06, sigma_log_scale: 0.02}
    proposal: {name: silhouette_driven, params: {fraction: 0.1}}
    likelihood:
      name: edge_silhouette
      params: {temperature: 4.0, natural_prior: 4.0, joint_limits: true}
    update: {name: tempered, params: {target_ess: 0.5, n_moves: 2, max_stages: 4}}
    n_particles: 300
    ess_threshold: 1.0
  # edges and silhouette fused with the detector's keypoints. On real frames the image terms
  # mislead (docs/results.md), so they enter with a high temperature, and the keypoint term
  # with weight 5 (tuning runs, first 120 frames, 2 seeds: mean fingertip error 11.0 px at
  # weight 3, 10.2 at 5, no better at 8 or 12; weight 1 gave 14.2 px on the first 100
  # frames); it is sharp, so the tempered update needs more stages to meet it without
  # degenerating (4 -> 12 stages: lost at frame 15 -> held on the first 100 frames).
  # The hand turns out of the image plane: a weak-perspective pose (roll and pitch). What
  # then limits the estimate is how well the moves explore the sharp posterior, not the
  # particle count (first 120 frames, 2 seeds, mean keypoint error: similarity pose, 300
  # particles, 2 moves 8.3 px; weak perspective 8.0-8.3; + 600 particles 7.2, 1200 7.4;
  # 8 moves per stage with 300 particles 6.8, 16 moves 7.0; docs/results.md).
  - name: fused
    state_space: joint
    pose: weak_perspective
    prior:
      name: heavy_tailed
      params: {sigma_deg: 8.0, tail_prob: 0.1, tail_scale: 4.0, reset_prob: 0.05,
               sigma_translation_px: 8.0, sigma_rotation_rad: 0.12, sigma_log_scale: 0.02,
               sigma_tilt_rad: 0.08}
    proposal: {name: keypoint_driven, params: {fraction: 0.3}}
    likelihood:
      name: edge_silhouette
      params: {temperature: 64.0, keypoints: 5.0, keypoint_dof: 10.0, joint_limits: true}
    update: {name: tempered, params: {target_ess: 0.5, n_moves: 8, max_stages: 12}}
    n_particles: 300
    ess_threshold: 1.0
    # a smoothed estimate beside the filtered one (backward simulation over the sequence;
    # its own generator, so the filtered results do not change)
    smoother: {n_trajectories: 100}
