"""The cardboard hand: layout, proportions, handedness, thumb sweep, DIP coupling."""

import numpy as np
import pytest
from skimage.measure import points_in_poly

from hand.model.cardboard import (
    HAND_POSES,
    MCP_POSITIONS,
    PHALANX_LENGTHS,
    apply_dip_coupling,
    cardboard_hand,
    dip_coupling_residual,
    named_pose,
)
from hand.model.joints import FINGERS, JOINT_LIMITS, JOINT_NAMES, joint_index
from hand.model.kinematics import ArticulatedModel

HL, HB = 160.0, 72.0


@pytest.fixture(scope="module")
def model():
    return ArticulatedModel(cardboard_hand(hand_length=HL, hand_breadth=HB))


def test_layout_matches_shared_joint_contract(model):
    assert model.joint_names == JOINT_NAMES
    assert model.end_effectors == tuple(f"{f}_distal" for f in FINGERS)
    assert model.n_links == 16 and model.link_names[0] == "palm"
    for j, name in enumerate(JOINT_NAMES):
        assert (model.lower[j], model.upper[j]) == JOINT_LIMITS[name]


def test_buchholz_proportions(model):
    spec = model.spec
    for f, segs in (("index", ("proximal", "middle", "distal")),
                    ("thumb", ("metacarpal", "proximal", "distal"))):  # fmt: skip
        for seg, frac in zip(segs, PHALANX_LENGTHS[f], strict=True):
            assert spec.link(f"{f}_{seg}").length == pytest.approx(frac * HL)
    for link in spec.links[1:]:
        assert 0.14 * HB <= link.width_base <= 0.25 * HB
        assert link.tip_width < link.width_base  # tapering distally
    # MCP joints sit where Buchholz puts them, relative to the middle MCP; right hand palm-on
    # => radial (thumb side) is the image right
    proj = model.project(np.zeros(20), [0, 0])
    mid = proj.base[0, proj.link_index("middle_proximal")]
    for f in ("index", "ring", "little"):
        along, radial = MCP_POSITIONS[f]
        p = proj.base[0, proj.link_index(f"{f}_proximal")] - mid
        assert p[0] == pytest.approx(radial * HB)
        assert p[1] == pytest.approx(-(along - MCP_POSITIONS["middle"][0]) * HL)
    # the middle fingertip is HL * (0.446 + 0.544) from the wrist
    wrist = (proj.quads[0, 0, 0] + proj.quads[0, 0, 1]) / 2
    assert wrist[1] - proj.tip[0, proj.link_index("middle_distal"), 1] == pytest.approx(
        HL * (0.446 + 0.266 + 0.170 + 0.108))  # fmt: skip


def test_handedness_puts_the_thumb_on_the_correct_side():
    for hand, sign in (("right", 1), ("left", -1)):
        m = ArticulatedModel(cardboard_hand(handedness=hand))
        tips = m.project(np.zeros(20), [160, 120]).end_effector_tips[0]
        assert sign * (tips[0, 0] - tips[2, 0]) > 40  # thumb well to the side of the middle
        assert sign * (tips[1, 0] - tips[4, 0]) > 30  # index nearer the thumb than the little
    with pytest.raises(ValueError, match="handedness"):
        cardboard_hand(handedness="both")


def test_abduction_is_positive_towards_the_thumb(model):
    q = np.zeros((2, 20))
    q[1, joint_index("little_abd")] = 20
    q[1, joint_index("index_abd")] = 20
    tips = model.project(q, [160, 120]).end_effector_tips
    assert tips[1, 1, 0] > tips[0, 1, 0] + 5 and tips[1, 4, 0] > tips[0, 4, 0] + 5


@pytest.mark.parametrize("joint", ["thumb_cmc_rot", "thumb_mcp", "thumb_ip"])
def test_thumb_flexion_sweeps_across_the_palm(model, joint):
    q = np.zeros((4, 20))
    q[:, joint_index(joint)] = [0, 20, 40, 60]
    proj = model.project(q, [160, 120])
    x = proj.end_effector_tips[:, 0, 0]
    assert np.all(np.diff(x) < -3)  # ulnar-wards, i.e. towards the little finger, in the image
    assert proj.front[:, proj.link_index("thumb_distal")].all()


def test_opposed_thumb_lies_over_the_palm(model):
    q = np.zeros(20)
    q[joint_index("thumb_cmc_rot")] = 80
    proj = model.project(q, [160, 120])
    palm = proj.quads[0, 0]
    assert points_in_poly(proj.tip[0, [1, 2]], palm).all()  # thumb MCP and IP over the palm


def test_named_poses_look_right(model):
    proj = model.project(np.stack([named_pose(n) for n in HAND_POSES]), [160, 120])
    names = list(HAND_POSES)
    fist, pinch = names.index("fist"), names.index("pinch")
    # fist: middle phalanges show their backs
    assert not proj.front[fist, proj.link_index("index_middle")]
    # pinch: thumb tip on index tip
    tips = proj.end_effector_tips
    assert np.linalg.norm(tips[pinch, 0] - tips[pinch, 1]) < 5
    assert model.within_limits(np.stack(list(HAND_POSES.values()))).all()
    with pytest.raises(KeyError, match="unknown hand pose"):
        named_pose("wave")


def test_dip_coupling_constraint():
    rng = np.random.default_rng(1)
    q = rng.uniform(0, 90, (5, 20))
    coupled = apply_dip_coupling(q)
    np.testing.assert_allclose(dip_coupling_residual(coupled), 0, atol=1e-12)
    assert np.abs(dip_coupling_residual(q)).max() > 1
    assert np.array_equal(np.delete(coupled, [7, 11, 15, 19], axis=1),
                          np.delete(q, [7, 11, 15, 19], axis=1))  # fmt: skip
    np.testing.assert_allclose(coupled[:, joint_index("ring_dip")],
                               q[:, joint_index("ring_pip")] * 2 / 3)  # fmt: skip
    with pytest.raises(ValueError, match="20 columns"):
        apply_dip_coupling(np.zeros((2, 19)))


def test_bad_hand_sizes_rejected():
    with pytest.raises(ValueError, match="hand_length"):
        cardboard_hand(hand_length=-3)
    with pytest.raises(ValueError, match="hand_breadth"):
        cardboard_hand(hand_breadth=0)
    for bad in (0.0, -1.0, float("nan"), "long", True):
        with pytest.raises(ValueError, match="distal_ratio"):
            cardboard_hand(distal_ratio=bad)


def test_distal_ratio_lengthens_the_four_fingers_distal_segments_only():
    plain, longer = cardboard_hand(), cardboard_hand(distal_ratio=1.3)
    for link in plain.links:
        other = longer.link(link.name)
        scaled = link.name.endswith("_distal") and not link.name.startswith("thumb")
        assert other.length == pytest.approx(link.length * (1.3 if scaled else 1.0), rel=1e-12)
