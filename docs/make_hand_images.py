"""Regenerate the example overlays in docs/images (run from the repository root).

``python docs/make_hand_images.py``: the cardboard hand in a few poses (drawn over synthetic
frames and on white, front faces green, back faces red) and the 2-D figure.
"""

from pathlib import Path

import numpy as np

from hand.hand_model import cardboard_hand, named_pose
from hand.kinematics import ArticulatedModel
from hand.observation import ObservationPipeline
from hand.overlay import draw_projection, save_png
from hand.spec import load_spec
from hand.synthetic import SyntheticRenderer

OUT = Path(__file__).with_name("images")
POSE = np.array([150.0, 122.0])


def crop(img: np.ndarray, k: int = 2) -> np.ndarray:
    """The central 200 x 220 (x k) window holding the hand."""
    return img[10 * k : 230 * k, 50 * k : 250 * k]


def grey(mask: np.ndarray) -> np.ndarray:
    """A boolean mask as a black / white RGB image."""
    return np.repeat((mask * 255).astype(np.uint8)[..., None], 3, axis=2)


def main() -> None:
    OUT.mkdir(exist_ok=True)
    rng = np.random.default_rng(7)
    spec = cardboard_hand()
    model = ArticulatedModel(spec)
    renderer = SyntheticRenderer(spec, rng=rng, blur_sigma=0.6)
    names = ("open", "fist", "pinch", "spread")
    proj = model.project(np.stack([named_pose(n) for n in names]), POSE)
    tiles = []
    for i, name in enumerate(names):
        frame = renderer.render(named_pose(name), POSE, rng)
        save_png(OUT / f"hand_{name}.png", draw_projection(frame.image, proj, i))
        tiles.append(crop(draw_projection(None, proj, i, upscale=2, fill_alpha=0.45)))
    save_png(OUT / "hand_poses.png", np.concatenate(tiles, axis=1))
    frame = renderer.render(named_pose("pinch"), POSE, rng)
    obs = ObservationPipeline().process(frame.image)
    save_png(
        OUT / "hand_observation.png",
        np.concatenate([frame.image, grey(obs.edges), grey(obs.silhouette)], axis=1),
    )
    fig = ArticulatedModel(load_spec("figure2d"))
    q = np.zeros((2, fig.n_joints))
    col = {n: i for i, n in enumerate(fig.joint_names)}
    moves = dict(left_shoulder=110, left_elbow=70, right_shoulder=-30, right_elbow=-90,
                 left_hip=35, left_knee=-60, neck=15)  # fmt: skip
    for name, value in moves.items():
        q[1, col[name]] = value
    fp = fig.project(q, [160, 120])
    tiles = [draw_projection(None, fp, i, fill_alpha=0.45) for i in range(2)]
    save_png(OUT / "figure2d.png", np.concatenate(tiles, axis=1))


if __name__ == "__main__":
    main()
