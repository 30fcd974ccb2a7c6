"""Regenerate the example overlays in docs/images (run from the repository root).

``python docs/make_hand_images.py``: the cardboard hand in a few poses (drawn over synthetic
frames and on white, front faces green, back faces red), the 2-D figure and, when the shared
CyberGlove data are found (``$HANDSMC_SHARED_DATA``, else ``../shared/data/real_glove``
beside the clone), the thumb-calibration figures with their numbers
(``python docs/make_hand_images.py thumb`` makes only those).
"""

import sys
from pathlib import Path

import numpy as np

from experiments.shared_data import shared_data_dir
from hand.model.cardboard import cardboard_hand, named_pose
from hand.model.kinematics import ArticulatedModel
from hand.model.observation import ObservationPipeline
from hand.model.overlay import draw_projection, save_png
from hand.model.spec import load_spec
from hand.model.synthetic import SyntheticRenderer

OUT = Path(__file__).with_name("images")
POSE = np.array([150.0, 122.0])
SHARED = shared_data_dir()


def crop(img: np.ndarray, k: int = 2) -> np.ndarray:
    """The central 200 x 220 (x k) window holding the hand."""
    return img[10 * k : 230 * k, 50 * k : 250 * k]


def grey(mask: np.ndarray) -> np.ndarray:
    """A boolean mask as a black / white RGB image."""
    return np.repeat((mask * 255).astype(np.uint8)[..., None], 3, axis=2)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    OUT.mkdir(exist_ok=True)
    if argv == ["thumb"]:
        thumb_calibration()
        return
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
    if (SHARED / "west_hogan_cyberglove").is_dir():
        thumb_calibration()
    else:
        print(f"{SHARED}: no CyberGlove data; thumb-calibration figures not made")


# ---------------------------------------------------------------- thumb calibration
def load_trials(subjects, calibrate: bool):
    """The cleaned 30 Hz repetitions as :func:`hand.motion.glove.load_r2g` gives them, with the
    thumb
    calibration (``calibrate=True``: exactly ``load_r2g``) or with the sign-and-units
    conversion alone (the mapping before the calibration)."""
    from hand.motion.glove import glove_to_joint_angles, load_r2g_raw
    from hand.motion.glove_cleaning import clean_trajectory
    from hand.motion.trajectory import JointTrajectory

    out = []
    for raw in load_r2g_raw(SHARED, subjects):
        traj = JointTrajectory(
            angles=glove_to_joint_angles(raw.glove, source=raw.source, calibrate=calibrate),
            times=raw.times, subject=raw.subject, obj=raw.obj, trial=raw.trial,
            source=raw.source,
        )  # fmt: skip
        out.append(clean_trajectory(traj, rate_hz=30.0, limits="clip", compare=raw.glove)[0])
    return out


def thumb_region(theta: np.ndarray, hand_length: float = 160.0) -> dict[str, np.ndarray]:
    """Where the thumb tip of each pose lies relative to the palm (right hand, palm on).

    ``along``: height above the wrist line in hand lengths; ``radial``: distance from the
    middle finger's axis towards the thumb in hand breadths; ``below``: under the wrist line
    (the palm patch's base); ``ulnar``: past the palm's ulnar border (its little-finger
    side), i.e. across the whole palm and beyond the little finger.
    """
    from hand.model.cardboard import BREADTH_RATIO, cardboard_hand
    from hand.model.kinematics import ArticulatedModel

    model = ArticulatedModel(cardboard_hand(hand_length))
    proj = model.project(np.asarray(theta, dtype=float), np.zeros(2), clip=True)
    palm = proj.quads[:, proj.link_index("palm")]
    tip = proj.end_effector_tips[:, 0]
    wrist_y, ulnar_x = palm[:, :, 1].max(axis=1), palm[:, :, 0].min(axis=1)
    return {
        "along": (wrist_y - tip[:, 1]) / hand_length,
        "radial": tip[:, 0] / (BREADTH_RATIO * hand_length),
        "below": tip[:, 1] > wrist_y,
        "ulnar": tip[:, 0] < ulnar_x,
    }


def _summary(theta: np.ndarray) -> dict[str, float]:
    r = thumb_region(theta)
    return {
        "rot_median": float(np.median(theta[:, 0])),
        "rot_p1": float(np.percentile(theta[:, 0], 1)),
        "rot_p99": float(np.percentile(theta[:, 0], 99)),
        "along_median": float(np.median(r["along"])),
        "radial_median": float(np.median(r["radial"])),
        "below": float(r["below"].mean()),
        "ulnar": float(r["ulnar"].mean()),
        "outside": float((r["below"] | r["ulnar"]).mean()),
    }


def _hand_tiles(theta: np.ndarray, titles: list[str], axes, hand_length: float = 90.0) -> None:
    from hand.model.cardboard import cardboard_hand
    from hand.model.kinematics import ArticulatedModel
    from hand.model.overlay import draw_projection

    model = ArticulatedModel(cardboard_hand(hand_length))
    # a fixed window: the whole open hand plus room for a thumb that leaves it
    lo, hi = np.array([-0.6, -0.56]) * hand_length, np.array([0.6, 0.78]) * hand_length
    shape = (int(hi[1] - lo[1]), int(hi[0] - lo[0]))
    proj = model.project(np.asarray(theta, dtype=float), -lo, clip=True)
    for n, (ax, title) in enumerate(zip(axes, titles, strict=True)):
        img = draw_projection(None, proj, n, image_shape=shape, upscale=2)
        ax.imshow(img)
        wrist = 2 * (-lo[1] + 0.5 * hand_length)
        ax.axhline(wrist, color="#3182bd", lw=0.6, ls="--")
        ax.set_title(title, fontsize=7)
        ax.set_axis_off()


def _figure(model, seq: np.ndarray, stats: dict, label: str, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    theta_b = model.to_joint_angles(model.bases)
    pick = np.sort(np.argsort(-theta_b[:, 0])[:7])  # the 7 most rotated thumbs, by index
    frames = np.linspace(0, seq.shape[0] - 1, 7).round().astype(int)
    fig, axes = plt.subplots(2, 7, figsize=(9.8, 3.6), dpi=110)
    _hand_tiles(theta_b[pick], [f"b{i}  rot {theta_b[i, 0]:.0f}°" for i in pick], axes[0])
    _hand_tiles(seq[frames], [f"frame {f}  rot {seq[f, 0]:.0f}°" for f in frames], axes[1])
    fig.suptitle(
        f"{label}: the 7 most rotated thumbs among the model's bases (top) and frames of "
        f"s6_harness_tied_t1 (bottom)\ntraining frames: thumb tip past the palm's ulnar border "
        f"{100 * stats['ulnar']:.1f} %, below the wrist (dashed) {100 * stats['below']:.1f} %",
        fontsize=8,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _tips_figure(before: np.ndarray, after: np.ndarray, stats: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hand.model.cardboard import BREADTH_RATIO, cardboard_hand, named_pose
    from hand.model.kinematics import ArticulatedModel

    hl = 160.0
    hb = BREADTH_RATIO * hl
    open_hand = ArticulatedModel(cardboard_hand(hl)).project(named_pose("open")[None], np.zeros(2))
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 4.4), dpi=110, sharex=True, sharey=True)
    for ax, theta, name in ((axes[0], before, "before"), (axes[1], after, "after")):
        r = thumb_region(theta, hl)
        for quad in open_hand.quads[0]:
            q = np.vstack([quad, quad[:1]])
            ax.plot(q[:, 0] / hb, (0.5 * hl - q[:, 1]) / hl, color="0.6", lw=0.6)
        ax.hexbin(r["radial"], r["along"], gridsize=45, bins="log", cmap="Reds", mincnt=1,
                  extent=(-1.1, 1.4, -0.35, 1.1))  # fmt: skip
        ax.axhline(0.0, color="#3182bd", ls="--", lw=0.8)
        ax.axvline(open_hand.quads[0, 0, :, 0].min() / hb, color="#3182bd", ls=":", lw=0.8)
        s = stats[name]
        ax.set_title(
            f"{name}: past the ulnar border {100 * s['ulnar']:.1f} %, "
            f"below the wrist {100 * s['below']:.1f} %",
            fontsize=8,
        )
        ax.set_xlabel("thumb tip, radial (hand breadths, thumb side +)", fontsize=8)
        ax.set_aspect(hl / hb)
    axes[0].set_ylabel("thumb tip above the wrist (hand lengths)", fontsize=8)
    fig.suptitle(
        "Thumb tips of the 33,087 training frames (subjects 1-5, 30 Hz) over the open hand; "
        "dashed: wrist line, dotted: ulnar border",
        fontsize=8,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def thumb_calibration() -> dict:
    """Before / after figures of the thumb calibration and the numbers on docs/hand_model.md."""
    from hand.motion.fixtures import DEMO_FIXTURE, load_fixture_trajectory
    from hand.motion.glove import TEST_SUBJECTS, TRAIN_SUBJECTS
    from hand.motion.natural_motion import DEFAULT_SETTINGS, NaturalMotionModel, learn

    stats: dict = {}
    theta: dict = {}
    for name, calibrate in (("before", False), ("after", True)):
        train = load_trials(TRAIN_SUBJECTS, calibrate)
        test = load_trials(TEST_SUBJECTS, calibrate)
        theta[name] = np.concatenate([t.angles for t in train])
        stats[name] = _summary(theta[name])
        stats[name + "_test"] = _summary(np.concatenate([t.angles for t in test]))
        if calibrate:
            model = NaturalMotionModel.default()
            seq = load_fixture_trajectory(DEMO_FIXTURE).angles
        else:  # the model and the excerpt as they were shipped before the calibration
            s = DEFAULT_SETTINGS
            model = learn(train, rng=np.random.default_rng(s["seed"]), variance=s["variance"],
                          n_bases=s["n_bases"], basis_method=s["basis_method"], graph=s["graph"],
                          min_count=s["min_count"], n_init=s["n_init"])  # fmt: skip
            demo = next(t for t in test if t.name == DEMO_FIXTURE)
            seq = demo.angles[:300]
        bases = thumb_region(model.to_joint_angles(model.bases))
        stats[name + "_bases_outside"] = np.flatnonzero(bases["below"] | bases["ulnar"]).tolist()
        seq_r = thumb_region(seq)
        stats[name + "_demo_outside"] = float((seq_r["below"] | seq_r["ulnar"]).mean())
        _figure(model, seq, stats[name], f"{name} the thumb calibration",
                OUT / f"thumb_calibration_{name}.png")  # fmt: skip
    _tips_figure(theta["before"], theta["after"], stats, OUT / "thumb_calibration_tips.png")
    for key, value in stats.items():
        if isinstance(value, dict):
            print(key, " ".join(f"{k}={v:.3f}" for k, v in value.items()))
        else:
            print(key, value)
    return stats


if __name__ == "__main__":
    main()
