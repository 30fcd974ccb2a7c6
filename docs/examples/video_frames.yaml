# Tutorial 5: track a folder of real frames (here: frames/ next to this file; relative paths
# resolve against this file's folder). docs/examples/video_frames.py renders the frames and
# copies this file beside them; then, from the repository root:
#   handsmc run tutorial-output/video_frames/video_frames.yaml --out runs/video
# Real images carry no ground truth: the tracker needs the state of the first frame, and the
# metrics need a joint-angle trajectory (truth_path, optional; without it only the estimate
# and the diagnostics are written).
name: my_video
object: {kind: hand, hand_length: 160}
motion_model: {source: shipped}
sequence:
  source: frames
  path: frames                  # a folder of images sorted by name, or a video file
  n_frames: 60
  observation: {segmentation: skin}   # or hsv, background (with a background image), otsu
  initial_pose:
    translation: [160.0, 120.0] # [tx, ty] pixels: where the model origin (mid-palm) is
    joint_angles:               # degrees; joints left out are 0
      thumb_cmc_rot: 6.9
      thumb_cmc_abd: -5.6
      thumb_mcp: 27.3
      thumb_ip: -3.8
      index_mcp: 37.6
      index_abd: 4.0
      index_pip: 11.9
      index_dip: 1.2
      middle_mcp: 37.0
      middle_abd: -4.1
      middle_pip: 12.5
      middle_dip: 1.3
      ring_mcp: 22.4
      ring_abd: 4.5
      ring_pip: 10.3
      ring_dip: 1.2
      little_mcp: 15.4
      little_abd: -3.8
      little_pip: 11.5
      little_dip: 1.2
  truth_path: package://hand/data/trajectories/s6_harness_tied_t1.csv
seeds: [0]
methods:
  - name: manifold_is
    state_space: config
    prior: {name: gaussian_ax, params: {sigma_deg: 3.0, sigma_translation_px: 2.0}}
    proposal: {name: manifold, params: {sigma: 0.1, sigma_deg: 2.0, sigma_translation_px: 2.0}}
    likelihood: edge_silhouette
    weighting: marginal
    n_particles: 100
