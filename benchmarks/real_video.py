"""Real camera frames: ``real_video.yaml``'s trackers and the keypoint detector, side by side.

Runs ``experiments/configs/real_video.yaml`` on the shared real frames
(``../shared/data/real_video/ge2019_realworld``: 300 frames, 2-D keypoint truth; a
non-commercial licence, read from there and never shipped) and, in the same run, scores the
keypoint detector's raw output (MediaPipe Hands, the ``detector`` extra) with the same
metrics. Prints a table and, unless ``--no-docs``, writes the generated real-video section
of ``docs/results.md`` and its images (``docs/images/real_video_maps.png``: the silhouette
and edge maps of four frames; ``docs/images/real_video_tracks.png``: the estimates on four
frames), with the data's licence beside them.

Usage::

    python benchmarks/real_video.py --workers 2 --json real_video.json
    python benchmarks/real_video.py --frames 20 --seeds 1 --no-docs       # a smoke run

Metrics (per method, mean over seeds): ``tracked_fraction`` (frames before the loss: 10
consecutive frames whose mean fingertip error exceeds 10 % of the hand length of the
initialisation fit), ``on_track_fraction``, ``tip_error_px`` (mean fingertip error),
``keypoint_error_px`` (mean over the 21 keypoints), ``jitter_px`` (mean frame-to-frame
change of the keypoint error vector: how much the estimate shakes about the truth), ``fps``
(filtering, one core per run) and ``evals_per_frame``. ``--json`` keys: ``<method>.<metric>``
for every method and for ``detector`` (its ``fps`` is MediaPipe's on this machine), plus
``hand_length_px``, ``threshold_px``, ``frames``, ``seeds``, ``targets`` and ``wall_s``.
"""

from __future__ import annotations

import argparse
import copy
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import smc  # noqa: E402
from benchmarks.paper_comparison import write_docs as _write_section  # noqa: E402
from experiments.experiment import run_experiment  # noqa: E402
from experiments.io import write_json  # noqa: E402
from experiments.loading import load_config  # noqa: E402
from experiments.metrics import (  # noqa: E402
    jitter_px,
    keypoint_errors_px,
    lost_at_frame,
    on_track_fraction,
    tracked_fraction,
)
from experiments.records import RunRecord  # noqa: E402
from experiments.runner import build_filter  # noqa: E402
from experiments.scene import cached_scene  # noqa: E402
from experiments.shared_data import display_path, real_video_dir  # noqa: E402
from hand.model.detector import MediaPipeHands, detector_available  # noqa: E402
from hand.model.keypoints import TIP_KEYPOINTS, model_keypoints  # noqa: E402
from hand.tracking.edge import EdgeLikelihood  # noqa: E402
from hand.tracking.keypoint_fit import fit_state_to_keypoints  # noqa: E402
from hand.tracking.silhouette import SilhouetteLikelihood  # noqa: E402

BEGIN = "<!-- BEGIN GENERATED: benchmarks/real_video.py -->"
END = "<!-- END GENERATED: benchmarks/real_video.py -->"
CONFIG = ROOT / "experiments" / "configs" / "real_video.yaml"
METRICS = ("tracked_fraction", "on_track_fraction", "tip_error_px", "keypoint_error_px",
           "jitter_px", "fps", "evals_per_frame")  # fmt: skip
SHOWN_FRAMES = (0, 60, 150, 240)


def score(est: np.ndarray, truth: np.ndarray, threshold: float, run: int) -> dict[str, Any]:
    """The metrics of one keypoint track against the truth."""
    kp_err, tip_err = keypoint_errors_px(est, truth, TIP_KEYPOINTS)
    lost = lost_at_frame(tip_err, threshold, run)
    return {
        "tracked_fraction": tracked_fraction(lost, len(tip_err)),
        "on_track_fraction": on_track_fraction(tip_err, threshold),
        "tip_error_px": float(np.nanmean(tip_err)),
        "keypoint_error_px": float(np.nanmean(kp_err)),
        "jitter_px": jitter_px(est, truth),
    }


def method_rows(
    records: list[Any], model: Any, truth: np.ndarray, threshold: float, run: int
) -> dict:
    """Per method: the metrics, mean over its seeds, and the per-seed tracked fractions; a
    method with a smoother has a second row, ``<method>_smoothed``, for the smoothed
    estimate (backward simulation over the whole sequence: offline, lower jitter)."""
    rows: dict[str, dict[str, Any]] = {}
    for name in dict.fromkeys(r.method for r in records):
        runs = [r for r in records if r.method == name and isinstance(r, RunRecord)]
        if not runs:
            continue
        tracks = {name: [r.frames.keypoints for r in runs]}
        if all(r.frames.smoothed is not None for r in runs):
            tracks[f"{name}_smoothed"] = [
                model_keypoints(model.project(r.frames.smoothed.angles, r.frames.smoothed.pose))
                for r in runs
            ]
        for label, kps in tracks.items():
            scored = [score(kp, truth, threshold, run) for kp in kps]
            row = {k: float(np.mean([s[k] for s in scored])) for k in scored[0]}
            row["fps"] = float(np.mean([r.summary.fps for r in runs]))
            row["evals_per_frame"] = float(np.mean([r.summary.evals_per_frame for r in runs]))
            row["tracked_by_seed"] = [s["tracked_fraction"] for s in scored]
            rows[label] = row
    return rows


def table(rows: dict[str, dict[str, Any]]) -> str:
    """A markdown table of the rows."""
    head = ("| method | tracked | on track | tip err (px) | keypoint err (px) | jitter (px) "
            "| fps | evals/frame |\n|---|---|---|---|---|---|---|---|")  # fmt: skip
    lines = [head]
    for name, r in rows.items():
        evals = "-" if r.get("evals_per_frame") is None else f"{r['evals_per_frame']:.0f}"
        lines.append(
            f"| {name} | {100 * r['tracked_fraction']:.1f} % | "
            f"{100 * r['on_track_fraction']:.1f} % | {r['tip_error_px']:.1f} | "
            f"{r['keypoint_error_px']:.1f} | {r['jitter_px']:.2f} | {r['fps']:.1f} | {evals} |"
        )
    return "\n".join(lines)


def targets(rows: dict[str, dict[str, Any]], hl: float) -> dict[str, bool | None]:
    """The issue's targets, met or not (``None``: not measured)."""
    e, d = rows.get("edges"), rows.get("detector")
    out: dict[str, bool | None] = {
        "edges.tracked_fraction >= 0.8": None if e is None else e["tracked_fraction"] >= 0.8,
        "edges.tip_error_px <= 0.1 HL": None if e is None else e["tip_error_px"] <= 0.1 * hl,
        "edges.fps >= 5": None if e is None else e["fps"] >= 5,
    }
    for name in ("fused", "fused_smoothed"):
        f = rows.get(name)
        if f is not None and d is not None:
            out[f"{name}.keypoint_error_px <= detector"] = (
                f["keypoint_error_px"] <= d["keypoint_error_px"]
            )
            out[f"{name}.jitter_px < detector"] = f["jitter_px"] < d["jitter_px"]
    return out


def search_start_error(config: Any, truth: np.ndarray) -> dict[str, float]:
    """How far ``init: search`` starts from the first frame's truth (no keypoints used)."""
    seq = config.sequence.model_copy(update={"init": "search", "n_frames": 1, "detector": None})
    scene = cached_scene(config.model_copy(update={"sequence": seq}))
    s = scene.sequence
    kp = model_keypoints(scene.model.project(s.initial_angles[None], s.initial_pose[None]))
    every, tips = keypoint_errors_px(kp, truth[:1], TIP_KEYPOINTS)
    return {"tip_error_px": float(tips[0]), "keypoint_error_px": float(every[0]),
            "hand_length_px": scene.hand_length_px}  # fmt: skip


def one_step_from_truth(scene: Any, config: Any, frames: range) -> dict[str, float]:
    """Why ``edges`` is lost: its filter started at the truth, one frame at a time.

    For each frame ``t``, the particles start at the cardboard hand fitted to frame
    ``t - 1``'s true keypoints (``fit_state_to_keypoints``, warm-started frame to frame),
    and ``edges`` filters frames ``t - 1`` and ``t``. Returned means over the frames: the
    fingertip error of its estimate at ``t``, of the truth's fit at ``t``, and of staying at
    ``t - 1``'s fit; and the edge and silhouette log likelihoods of the estimate minus those
    of the truth's fit (positive: the likelihood prefers the estimate).
    """
    method = config.method("edges").model_copy(deep=True)
    method.likelihood.params["natural_prior"] = 0.0  # the image terms alone
    pf0, space, plugins = build_filter(scene, method, 0)
    model, seq = scene.model, scene.sequence
    truth = seq.truth_keypoints
    fit = seq.fit
    x = np.concatenate([fit.pose[:3], [0.0], fit.joint_angles])
    fits = {}
    for t in range(max(frames) + 1):
        x, _, _ = fit_state_to_keypoints(model, truth[t], x)
        fits[t] = space.from_render(x[None, 4:], np.array([[x[0], x[1], x[2], np.exp(x[3])]]))[0]
    lik = plugins["likelihood"]
    edge = next(term for term, _ in lik.terms if isinstance(term, EdgeLikelihood))
    sil = next(term for term, _ in lik.terms if isinstance(term, SilhouetteLikelihood))

    def tips(state: np.ndarray, t: int) -> float:
        angles, pose = space.to_render(state[None])
        kp = model_keypoints(model.project(angles, pose))
        return float(keypoint_errors_px(kp, truth[t : t + 1], TIP_KEYPOINTS)[1][0])

    rows = []
    for t in frames:
        start = fits[t - 1]
        spread = np.concatenate([[1.0, 1.0, 0.01, 0.005], np.ones(space.dim - 4)])
        initial = smc.GaussianInitial(start, np.diag(spread**2))
        pf = smc.ParticleFilter(
            initial=initial, prior=plugins["prior"], likelihood=lik, update=plugins["update"],
            n_particles=method.n_particles, ess_threshold=1.0, seed=t,
        )  # fmt: skip
        obs = [copy.copy(seq.observations[s]) for s in (t - 1, t)]
        for o in obs:
            o.cache = {}
        est = pf.run(obs).means[1]
        both = np.stack([est, fits[t]])
        rows.append((tips(est, t), tips(fits[t], t), tips(start, t),
                     float(np.diff(edge.log_likelihood(both, obs[1]))[0] * -1),
                     float(np.diff(sil.log_likelihood(both, obs[1]))[0] * -1)))  # fmt: skip
    keys = ("estimate_tip_error_px", "truth_fit_tip_error_px", "stay_tip_error_px",
            "edge_ll_estimate_minus_truth", "silhouette_ll_estimate_minus_truth")  # fmt: skip
    return dict(zip(keys, np.mean(rows, axis=0).tolist(), strict=True))


def write_images(docs: Path, scene: Any, records: list[Any], data: Path) -> list[str]:
    """The maps and tracks figures (and the data's licence beside them)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hand.model.overlay import draw_projection

    seq = scene.sequence
    shown = [t for t in SHOWN_FRAMES if t < seq.n_frames]
    images = docs / "images"
    images.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, len(shown), figsize=(2.6 * len(shown), 7.8))
    axes = np.atleast_2d(axes).reshape(3, len(shown))
    for j, t in enumerate(shown):
        obs = seq.observations[t]
        for i, (img, title) in enumerate(
            ((seq.images[t], f"frame {t}"), (obs.silhouette, "learned skin"),
             (obs.edges, "edges near skin"))  # fmt: skip
        ):
            axes[i, j].imshow(img, cmap="gray")
            axes[i, j].set_title(title, fontsize=8)
            axes[i, j].axis("off")
    fig.tight_layout()
    fig.savefig(images / "real_video_maps.png", dpi=80)
    plt.close(fig)
    methods = list(dict.fromkeys(r.method for r in records if isinstance(r, RunRecord)))
    fig, axes = plt.subplots(len(methods), len(shown), figsize=(2.6 * len(shown),
                                                                2.7 * len(methods)))  # fmt: skip
    axes = np.atleast_2d(axes).reshape(len(methods), len(shown))
    for i, name in enumerate(methods):
        run = next(r for r in records if isinstance(r, RunRecord) and r.method == name)
        for j, t in enumerate(shown):
            proj = scene.model.project(run.frames.estimate_angles[t], run.frames.estimate_pose[t])
            axes[i, j].imshow(draw_projection(seq.images[t], proj))
            if seq.truth_keypoints is not None:
                kp = seq.truth_keypoints[t]
                axes[i, j].plot(kp[:, 0], kp[:, 1], "r.", ms=3)
            axes[i, j].set_title(f"{name}, frame {t}", fontsize=8)
            axes[i, j].axis("off")
    fig.tight_layout()
    fig.savefig(images / "real_video_tracks.png", dpi=80)
    plt.close(fig)
    if (data / "LICENSE").is_file():
        shutil.copyfile(data / "LICENSE", images / "real_video_LICENSE")
    return ["images/real_video_maps.png", "images/real_video_tracks.png"]


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, help="write the figures here")
    ap.add_argument("--data", type=Path, default=None, help="the ge2019_realworld folder")
    ap.add_argument("--frames", type=int, default=None, help="the first N frames only")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--methods", default=None, help="comma-separated subset")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "out" / "real_video")
    ap.add_argument("--docs", type=Path, default=ROOT / "docs")
    ap.add_argument("--no-docs", action="store_true", help="do not touch docs/")
    ap.add_argument("--no-step", action="store_true", help="skip the from-the-truth diagnosis")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    data = args.data or real_video_dir()
    if not (data / "frames").is_dir():
        print(f"real-video data not found at {data} (set --data or $HANDSMC_REAL_VIDEO)")
        return 2
    config = load_config(CONFIG)
    seq = config.sequence.model_copy(update={"path": str(data), "n_frames": args.frames})
    methods = config.methods
    if args.methods:
        wanted = args.methods.split(",")
        methods = [m for m in methods if m.name in wanted]
    config = config.model_copy(
        update={"sequence": seq, "seeds": list(range(args.seeds)), "methods": methods}
    )
    scene = cached_scene(config)
    hl = scene.hand_length_px
    threshold = config.metrics.lost_fraction * hl
    truth = scene.sequence.truth_keypoints
    result = run_experiment(config, args.out, workers=args.workers, progress=False,
                            mode="overwrite")  # fmt: skip
    rows = method_rows(
        list(result.records), scene.model, truth, threshold, config.metrics.lost_run
    )
    if detector_available():
        t1 = time.perf_counter()
        raw = MediaPipeHands().detect(scene.sequence.images)
        fps = len(raw) / (time.perf_counter() - t1)
        rows["detector"] = {**score(raw, truth, threshold, config.metrics.lost_run), "fps": fps,
                            "evals_per_frame": None, "tracked_by_seed": []}  # fmt: skip
    text = table(rows)
    met = targets(rows, hl)
    print(text)
    print(f"hand length {hl:.1f} px, loss threshold {threshold:.1f} px; notes: "
          + "; ".join(result.notes + scene.sequence.notes))  # fmt: skip
    for k, v in met.items():
        print(f"  target {k}: {'met' if v else 'missed' if v is not None else 'not measured'}")
    search = None
    if not args.no_step and truth is not None:
        search = search_start_error(config, truth)
        print("init: search, first frame:", ", ".join(f"{k} {v:.1f}" for k, v in search.items()))
    step = None
    if "edges" in rows and not args.no_step and truth is not None:
        step = one_step_from_truth(scene, config, range(2, min(100, scene.sequence.n_frames), 4))
        print("edges started at the truth, one frame:",
              ", ".join(f"{k} {v:.1f}" for k, v in step.items()))  # fmt: skip
    figures: dict[str, Any] = {f"{m}.{k}": r.get(k) for m, r in rows.items() for k in METRICS}
    figures.update({
        "hand_length_px": hl, "threshold_px": threshold, "frames": scene.sequence.n_frames,
        "seeds": args.seeds, "targets": met, "wall_s": time.perf_counter() - t0,
    })  # fmt: skip
    if step is not None:
        figures.update({f"edges_from_truth.{k}": v for k, v in step.items()})
    if search is not None:
        figures.update({f"search_start.{k}": v for k, v in search.items()})
    if args.json:
        write_json(args.json, figures)
    if not args.no_docs:
        pictures = write_images(args.docs, scene, list(result.records), data)
        section = "\n".join([
            "Generated by `python benchmarks/real_video.py --workers 2` on "
            f"`{display_path(data)}` ({scene.sequence.n_frames} frames, {args.seeds} seeds; "
            f"hand length of the initialisation fit {hl:.0f} px, loss threshold "
            f"{threshold:.1f} px). The detector row is MediaPipe Hands' raw output, scored "
            "the same way.", "", text, "",
            *[f"- target {k}: **{'met' if v else 'missed'}**" for k, v in met.items()
              if v is not None],
            *([] if search is None else [
                "", "`init: search` (no keypoints: silhouette moments, basis configurations and "
                "named poses, refined by the likelihood; `object.hand_length` 160) starts "
                f"{search['tip_error_px']:.1f} px from the true fingertips of frame 0 (keypoints "
                f"{search['keypoint_error_px']:.1f} px), against the keypoint fit's "
                f"{float(np.nanmean(scene.sequence.fit.residuals_px)):.1f} px."]),
            *([] if step is None else [
                "", "`edges` started at the truth's fit of the previous frame, one frame "
                "(frames 2, 6, ..., 98, the image terms alone): "
                + ", ".join(f"{k.replace('_', ' ')} {v:.1f}" for k, v in step.items()) + "."]),
            "", *[f"![{Path(p).stem}]({p})" for p in pictures], "",
            "The frames are © Snap Inc., non-commercial research and education only "
            "(images/real_video_LICENSE).",
        ])  # fmt: skip
        _write_section(args.docs, section, BEGIN, END)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
