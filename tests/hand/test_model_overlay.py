"""Overlays: green front faces, red back faces, PNG and GIF output."""

import imageio.v3 as iio
import numpy as np
import pytest
from skimage.draw import polygon

from hand.hand_model import cardboard_hand, named_pose
from hand.kinematics import ArticulatedModel
from hand.overlay import draw_projection, overlay_sequence, save_gif, save_png


@pytest.fixture(scope="module")
def proj():
    model = ArticulatedModel(cardboard_hand())
    return model.project(np.stack([named_pose("open"), named_pose("fist")]), [160, 120])


def mean_colour(img, quad):
    c = quad.mean(axis=0)
    rr, cc = polygon((quad[:, 1] - c[1]) * 0.5 + c[1], (quad[:, 0] - c[0]) * 0.5 + c[0])
    return img[rr, cc].astype(float).mean(axis=0)


def test_front_green_back_red(proj):
    img = draw_projection(None, proj, 1)
    back = proj.link_names.index("middle_middle")
    assert not proj.front[1, back]
    r, g, _ = mean_colour(img, proj.quads[1, back])
    assert r > g + 30
    palm = mean_colour(img, proj.quads[1, 0])
    assert palm[1] > palm[0] + 30
    # untouched background stays white
    assert (img[5, 5] == 255).all()


def test_save_png_gif_and_sequence(tmp_path, proj):
    frames = np.zeros((2, 240, 320, 3), np.uint8)
    seq = overlay_sequence(frames, proj, upscale=2)
    assert seq.shape == (2, 480, 640, 3)
    png = save_png(tmp_path / "a.png", seq[0])
    assert np.array_equal(iio.imread(png), seq[0])
    gif = save_gif(tmp_path / "a.gif", seq, fps=5)
    back = iio.imread(gif, index=None)
    assert back.shape[0] == 2
    with pytest.raises(ValueError, match=".gif"):
        save_gif(tmp_path / "a.png", seq)
    with pytest.raises(IndexError):
        draw_projection(None, proj, 5)
    with pytest.raises(ValueError, match="frames"):
        overlay_sequence(frames[:1], proj)
