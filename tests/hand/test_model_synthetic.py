"""Synthetic frames and the observation pipeline (edges, silhouettes) on them."""

import numpy as np
import pytest
from scipy import ndimage as ndi

from hand.model.cardboard import cardboard_hand, named_pose
from hand.model.kinematics import ArticulatedModel
from hand.model.observation import Observation, ObservationPipeline
from hand.model.spec import load_spec
from hand.model.synthetic import SyntheticRenderer, clutter_background, perturb_proportions

POSE = np.array([160.0, 120.0])


@pytest.fixture(scope="module")
def spec():
    return cardboard_hand()


def iou(a, b):
    return (a & b).sum() / (a | b).sum()


def test_frame_and_ground_truth(spec):
    rng = np.random.default_rng(0)
    r = SyntheticRenderer(spec, rng=rng)
    f = r.render(named_pose("fist"), POSE, rng)
    assert f.image.shape == (240, 320, 3) and f.image.dtype == np.uint8
    proj = ArticulatedModel(spec).project(named_pose("fist"), POSE)
    np.testing.assert_allclose(f.tips_2d, proj.end_effector_tips[0])
    np.testing.assert_allclose(f.joints_2d, proj.base[0])
    assert f.silhouette.sum() > 3000
    # the hand is skin-coloured where the ground truth says so, the clutter is not
    hand_px = f.image[f.silhouette].astype(float).mean(axis=0)
    assert hand_px[0] > hand_px[1] > hand_px[2]
    assert np.abs(f.image.astype(int) - r.background).max() > 50


def test_same_seed_bit_identical_and_noise_blur_options(spec):
    def make(seed, **kw):
        rng = np.random.default_rng(seed)
        return SyntheticRenderer(spec, rng=rng, **kw).render(named_pose("open"), POSE, rng).image

    assert np.array_equal(make(4), make(4))
    assert not np.array_equal(make(4), make(5))
    clean = make(4, noise_sigma=0)
    noisy = make(4, noise_sigma=8)
    assert 5 < np.std(noisy.astype(float) - clean) < 11
    blurred = make(4, noise_sigma=0, blur_sigma=2)
    grad = lambda im: np.percentile(np.abs(np.diff(im.astype(float), axis=1)), 99.5)  # noqa: E731
    assert grad(blurred) < 0.6 * grad(clean)


def test_model_mismatch_changes_proportions_slightly(spec):
    rng = np.random.default_rng(2)
    other = perturb_proportions(spec, 0.05, rng)
    ratios = np.array([b.length / a.length for a, b in zip(spec.links, other.links, strict=True)])
    assert np.all(np.abs(ratios - 1) <= 0.05) and np.std(ratios) > 0.005
    r = SyntheticRenderer(spec, rng=rng, mismatch=0.05)
    f = r.render(named_pose("open"), POSE, rng)
    model_tips = ArticulatedModel(spec).project(named_pose("open"), POSE).end_effector_tips[0]
    err = np.linalg.norm(f.tips_2d - model_tips, axis=1)
    assert 0.3 < err.max() < 15  # truth from the rendered (mismatched) hand, close to model
    with pytest.raises(ValueError, match="relative mismatch"):
        perturb_proportions(spec, 1.5, rng)


@pytest.mark.parametrize("name", ["open", "fist", "pinch"])
def test_pipeline_edges_lie_on_the_model_outline(spec, name):
    rng = np.random.default_rng(11)
    r = SyntheticRenderer(spec, rng=rng, blur_sigma=0.7)
    f = r.render(named_pose(name), POSE, rng)
    obs = ObservationPipeline().process(f.image)
    assert isinstance(obs, Observation) and obs.image_shape == (240, 320)
    assert obs.cache == {}
    dist = ndi.distance_transform_edt(~obs.edges)
    sil = f.silhouette
    outline = sil & ~ndi.binary_erosion(sil)
    assert (dist[outline] <= 2).mean() > 0.9
    assert (dist[outline] <= 1).mean() > 0.7
    assert obs.edges[~ndi.binary_dilation(sil, iterations=3)].sum() > 500  # clutter edges too
    assert iou(obs.silhouette, sil) > 0.9


def test_background_subtraction_and_grey_frames(spec):
    rng = np.random.default_rng(5)
    r = SyntheticRenderer(spec, rng=rng)
    f = r.render(named_pose("spread"), POSE, rng)
    bg = ObservationPipeline(segmentation="background", background=r.background)
    assert iou(bg.process(f.image).silhouette, f.silhouette) > 0.85
    grey = f.image.mean(axis=2).astype(np.uint8)
    obs = ObservationPipeline(
        segmentation="background", background=r.background.mean(axis=2).astype(np.uint8)
    ).process(grey)
    assert iou(obs.silhouette, f.silhouette) > 0.6 and obs.edges.any()
    with pytest.raises(ValueError, match="needs a colour"):
        ObservationPipeline(segmentation="skin").process(grey)
    hsv = ObservationPipeline(segmentation="hsv").process(f.image)
    assert iou(hsv.silhouette, f.silhouette) > 0.8


def test_pipeline_rejects_bad_input():
    p = ObservationPipeline()
    with pytest.raises(ValueError, match="shape"):
        p.process(np.zeros((4, 4, 2)))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        p.process(np.full((4, 4), 3.0))
    with pytest.raises(ValueError, match="segmentation"):
        ObservationPipeline(segmentation="magic")
    with pytest.raises(ValueError, match="background image"):
        ObservationPipeline(segmentation="background")
    with pytest.raises(ValueError, match="low_threshold"):
        ObservationPipeline(low_threshold=0.5, high_threshold=0.1)
    assert not ObservationPipeline(segmentation="none").process(np.zeros((8, 8))).silhouette.any()


def test_sequences_and_the_second_object():
    rng = np.random.default_rng(9)
    fig = load_spec("figure2d")
    r = SyntheticRenderer(fig, rng=rng, skin_rgb=(200, 120, 90))
    q = np.zeros((3, 9))
    q[:, 1] = [0, 40, 80]  # left shoulder raises the arm
    seq = r.render_sequence(q, POSE, rng)
    assert len(seq) == 3 and seq.images.shape == (3, 240, 320, 3)
    assert seq.tips_2d.shape == (3, 5, 2) and np.array_equal(seq.background, r.background)
    hand_y = seq.tips_2d[:, 1, 1]  # left forearm tip rises
    assert np.all(np.diff(hand_y) < -5)
    with pytest.raises(TypeError, match="Generator"):
        clutter_background((10, 10), rng=None)
