"""Overlays: green front faces, red back faces, PNG and GIF output."""

import imageio.v3 as iio
import numpy as np
import pytest

from hand.model.cardboard import cardboard_hand, named_pose
from hand.model.kinematics import ArticulatedModel
from hand.model.overlay import draw_projection, overlay_sequence, save_gif, save_png
from hand.model.render import render_labels


@pytest.fixture(scope="module")
def proj():
    model = ArticulatedModel(cardboard_hand())
    return model.project(np.stack([named_pose("open"), named_pose("fist")]), [160, 120])


def test_front_green_back_red(proj):
    img = draw_projection(None, proj, 1, fill_alpha=1.0, draw_joints=False)
    labels = render_labels(proj)[1]
    back = np.isin(labels, np.flatnonzero(~proj.front[1]))
    front = np.isin(labels, np.flatnonzero(proj.front[1]))
    assert back.sum() > 100 and front.sum() > 1000
    r, g, _ = np.median(img[back].astype(float), axis=0)
    assert r > g + 100  # nearer patches drawn last: owners' colours show
    r, g, _ = np.median(img[front].astype(float), axis=0)
    assert g > r + 100
    assert (img[5, 5] == 255).all()  # untouched background stays white
    # translucent fills let the frame show through
    frame = np.zeros((240, 320, 3), np.uint8)
    soft = draw_projection(frame, proj, 0, fill_alpha=0.3)
    assert 0 < soft[labels == 0].mean() < 120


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
