"""Forward kinematics and projection: L cos(phi), back faces, depth, pose, limits, reference."""

import numpy as np
import pytest

from hand.model.cardboard import cardboard_hand
from hand.model.kinematics import ArticulatedModel
from hand.model.spec import ArticulatedSpec, load_spec
from hand.testing import project_reference

FLEX = [0, -1, 0]
LENGTHS = (30.0, 20.0, 12.0)


@pytest.fixture(scope="module")
def finger():
    links = [dict(name="base", length=40, width_base=30)]
    parent = "base"
    for i, length in enumerate(LENGTHS):
        links.append(dict(name=f"p{i}", parent=parent, length=length, width_base=10,
                          width_tip=8, joints=[dict(name=f"f{i}", axis=FLEX,
                                                    limits=[-10, 120])]))  # fmt: skip
        parent = f"p{i}"
    return ArticulatedModel(ArticulatedSpec.model_validate(dict(name="finger", links=links)))


def finger_length(proj):
    return np.linalg.norm(proj.tip[:, 3] - proj.base[:, 1], axis=1)


def test_straight_finger_has_full_projected_length(finger):
    proj = finger.project(np.zeros(3), [100, 200])
    assert finger_length(proj)[0] == pytest.approx(sum(LENGTHS))
    # upright: the finger points up the image (y decreases), centred on the base's axis
    assert proj.tip[0, 3, 1] == pytest.approx(200 - 40 - sum(LENGTHS))
    assert proj.tip[0, 3, 0] == pytest.approx(100)
    assert proj.front.all()


@pytest.mark.parametrize("phi", [0, 20, 45, 70, 89])
def test_projected_length_is_L_cos_phi_and_depth_L_sin_phi(finger, phi):
    proj = finger.project(np.array([phi, 0, 0]), [0, 0])
    seg = np.linalg.norm(proj.tip[0, 1:] - proj.base[0, 1:], axis=1)
    np.testing.assert_allclose(seg, np.array(LENGTHS) * np.cos(np.radians(phi)), atol=1e-9)
    # centre depths accumulate L sin(phi) along the chain (larger = nearer the camera)
    s = np.sin(np.radians(phi))
    expect = [LENGTHS[0] * s / 2, LENGTHS[0] * s + LENGTHS[1] * s / 2,
              (LENGTHS[0] + LENGTHS[1]) * s + LENGTHS[2] * s / 2]  # fmt: skip
    np.testing.assert_allclose(proj.depth[0, 1:], expect, atol=1e-9)
    np.testing.assert_allclose(proj.facing[0, 1:], np.cos(np.radians(phi)), atol=1e-12)


def test_cumulative_flexion_of_90_projects_to_zero_and_past_90_shows_the_back(finger):
    proj = finger.project(np.array([[30, 60, 0], [50, 40, 0], [40, 70, 40]]), [0, 0])
    # at 90 deg cumulative flexion the distal segment is seen end-on
    assert np.linalg.norm(proj.tip[0, 3] - proj.base[0, 3]) == pytest.approx(
        LENGTHS[2] * np.cos(np.radians(90)), abs=1e-9)  # fmt: skip
    assert np.linalg.norm(proj.tip[1, 2:] - proj.base[1, 2:], axis=1).max() < 1e-9
    assert proj.front[2].tolist() == [True, True, False, False]  # 40, 110, 150 deg
    # past 90 deg the segment folds back towards the base (y increases again)
    assert proj.tip[2, 3, 1] > proj.base[2, 3, 1]


def test_pose_rotation_scale_and_translation(finger):
    q = np.zeros((3, 3))
    pose = np.array([[50, 60, 0, 1], [50, 60, np.pi / 2, 1], [50, 60, 0, 2]])
    proj = finger.project(q, pose)
    up = proj.tip[0, 3] - proj.base[0, 0]
    assert up[0] == pytest.approx(0) and up[1] < 0
    left = proj.tip[1, 3] - proj.base[1, 0]  # counter-clockwise quarter turn: up -> left
    assert left[0] == pytest.approx(up[1]) and left[1] == pytest.approx(0, abs=1e-9)
    np.testing.assert_allclose(proj.tip[2] - [50, 60], 2 * (proj.tip[0] - [50, 60]))
    np.testing.assert_allclose(proj.depth[2], 2 * proj.depth[0])


def test_quad_corner_order_and_widths(finger):
    proj = finger.project(np.zeros(3), [0, 0])
    q = proj.quads[0, 1]  # p0: width 10 at the base, 8 at the tip, pointing up
    assert np.linalg.norm(q[0] - q[1]) == pytest.approx(10)
    assert np.linalg.norm(q[3] - q[2]) == pytest.approx(8)
    # laterals are edges 0-3 and 1-2; "left" is the link's +v side = image left when upright
    assert q[0, 0] < q[1, 0] and q[3, 0] < q[2, 0]
    np.testing.assert_allclose((q[0] + q[1]) / 2, proj.base[0, 1])
    np.testing.assert_allclose((q[2] + q[3]) / 2, proj.tip[0, 1])


@pytest.mark.parametrize("which", ["hand", "figure2d"])
def test_vectorised_projection_equals_per_pose_reference(which):
    model = ArticulatedModel(cardboard_hand() if which == "hand" else load_spec("figure2d"))
    rng = np.random.default_rng(3)
    n = 25
    q = rng.uniform(model.lower - 20, model.upper + 20, (n, model.n_joints))
    pose = np.column_stack([rng.uniform(0, 320, n), rng.uniform(0, 240, n),
                            rng.uniform(-np.pi, np.pi, n), rng.uniform(0.5, 2, n)])  # fmt: skip
    a, b = model.project(q, pose), project_reference(model, q, pose)
    for field in ("quads", "depth", "base", "tip", "facing"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), atol=1e-9, err_msg=field)
    assert np.array_equal(a.front, b.front)
    # two-column poses are rotation 0, scale 1
    c = model.project(q, pose[:, :2])
    d = project_reference(model, q, np.column_stack([pose[:, :2], np.zeros(n), np.ones(n)]))
    np.testing.assert_allclose(c.quads, d.quads, atol=1e-9)


@pytest.mark.parametrize("which", ["hand", "figure2d"])
def test_tilted_projection_equals_per_pose_reference(which):
    model = ArticulatedModel(cardboard_hand() if which == "hand" else load_spec("figure2d"))
    rng = np.random.default_rng(4)
    n = 25
    q = rng.uniform(model.lower, model.upper, (n, model.n_joints))
    pose = np.column_stack([rng.uniform(0, 320, n), rng.uniform(0, 240, n),
                            rng.uniform(-np.pi, np.pi, n), rng.uniform(0.5, 2, n),
                            rng.uniform(-1.2, 1.2, n), rng.uniform(-1.2, 1.2, n)])  # fmt: skip
    a, b = model.project(q, pose), project_reference(model, q, pose)
    for field in ("quads", "depth", "base", "tip", "facing"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), atol=1e-9, err_msg=field)
    assert np.array_equal(a.front, b.front)
    # zero roll and pitch is the similarity, bit for bit
    flat = model.project(q, pose[:, :4])
    level = model.project(q, np.column_stack([pose[:, :4], np.zeros((n, 2))]))
    for field in ("quads", "depth", "base", "tip", "facing"):
        assert np.array_equal(getattr(flat, field), getattr(level, field)), field


def test_pitch_and_roll_foreshorten_the_open_hand():
    """Pitching the flat open hand shortens it along the fingers by cos(pitch) and leaves
    its breadth; rolling narrows the breadth by cos(roll) and leaves its length."""
    model = ArticulatedModel(cardboard_hand(hand_length=160))
    q = np.zeros(model.n_joints)

    def extent(pose):
        pts = model.project(q, pose).quads[0].reshape(-1, 2)
        return np.ptp(pts[:, 0]), np.ptp(pts[:, 1])  # (breadth: x, length: y)

    width, height = extent([100, 100, 0, 1, 0, 0])
    w, h = extent([100, 100, 0, 1, 0, 0.6])
    assert h == pytest.approx(height * np.cos(0.6), rel=1e-9) and w == pytest.approx(width)
    w, h = extent([100, 100, 0, 1, 0.6, 0])
    assert w == pytest.approx(width * np.cos(0.6), rel=1e-9) and h == pytest.approx(height)
    # a bad pose width names the accepted layouts
    with pytest.raises(ValueError, match=r"\(N, 6\) \[tx, ty, rotation_rad, scale, roll_rad"):
        model.project(q, [1, 2, 3, 4, 5])


def test_joint_limits_enforced_where_asked():
    model = ArticulatedModel(cardboard_hand())
    rng = np.random.default_rng(0)
    q = rng.uniform(model.lower - 40, model.upper + 40, (50, model.n_joints))
    inside = model.within_limits(q)
    assert not inside.all()
    clipped = model.clip(q)
    assert model.within_limits(clipped).all()
    np.testing.assert_allclose(model.project(q, [0, 0], clip=True).quads,
                               model.project(clipped, [0, 0]).quads)  # fmt: skip
    # without clip the angles are used as given
    assert not np.allclose(model.project(q, [0, 0]).quads, model.project(clipped, [0, 0]).quads)
    model.validate_limits(clipped)
    bad = clipped.copy()
    bad[7, 6] = model.upper[6] + 1
    with pytest.raises(ValueError, match=r"joint_angles\[7\]: joint 'index_pip'"):
        model.validate_limits(bad)


def test_bad_inputs_raise_clear_errors(finger):
    with pytest.raises(ValueError, match=r"joint_angles must have shape \(N, 3\)"):
        finger.project(np.zeros((2, 4)), [0, 0])
    with pytest.raises(ValueError, match="NaN"):
        finger.project(np.array([np.nan, 0, 0]), [0, 0])
    with pytest.raises(ValueError, match=r"pose must have shape"):
        finger.project(np.zeros((2, 3)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="scale"):
        finger.project(np.zeros(3), [0, 0, 0, -1])
    with pytest.raises(TypeError, match="ArticulatedSpec"):
        ArticulatedModel({"name": "x"})


def test_projection_helpers():
    model = ArticulatedModel(cardboard_hand())
    proj = model.project(np.zeros((4, 20)), [160, 120])
    assert proj.n_poses == 4
    tips = proj.end_effector_tips
    assert tips.shape == (4, 5, 2)
    np.testing.assert_allclose(tips[:, 2], proj.tip[:, proj.link_index("middle_distal")])
    sub = proj.take(np.array([1, 3]))
    assert sub.n_poses == 2 and sub.link_names == proj.link_names
    with pytest.raises(KeyError, match="unknown link"):
        proj.link_index("wrist")


def test_projection_checks_shapes_and_fills_defaults():
    from hand.model.kinematics import Projection

    quads = np.zeros((2, 3, 4, 2))
    p = Projection(quads=quads, front=np.ones((2, 3), bool), depth=np.zeros((2, 3)),
                   base=np.zeros((2, 3, 2)), tip=np.zeros((2, 3, 2)))  # fmt: skip
    assert p.link_names == ("link0", "link1", "link2") and (p.facing == 1).all()
    with pytest.raises(ValueError, match=r"Projection.depth must have shape \(2, 3\)"):
        Projection(quads=quads, front=np.ones((2, 3), bool), depth=np.zeros(2),
                   base=np.zeros((2, 3, 2)), tip=np.zeros((2, 3, 2)))  # fmt: skip
