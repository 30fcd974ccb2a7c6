"""Write docs/natural_motion.md and its plots from the manifold-coverage results.

Used by ``benchmarks/manifold_coverage.py`` (full runs write ``docs/``). Plots (matplotlib,
Agg backend) go to ``<docs>/images/``: the explained-variance curve of the training split,
the shipped model's manifold graph and its basis configurations drawn as small hands.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402

from hand.motion.natural_motion import DEFAULT_SETTINGS, NaturalMotionModel  # noqa: E402

IMAGES = ("explained_variance.png", "manifold_graph.png", "basis_configurations.png")


def plot_explained_variance(curve: np.ndarray, path: Path) -> Path:
    """Per-component and cumulative explained variance with the 90 % / 95 % marks."""
    curve = np.asarray(curve)
    per = np.diff(np.concatenate([[0.0], curve]))
    n = np.arange(1, curve.shape[0] + 1)
    fig, ax = plt.subplots(figsize=(6.0, 3.6), dpi=110)
    ax.bar(n, per, color="#9ecae1", label="per component")
    ax.plot(n, curve, "o-", color="#08519c", ms=4, label="cumulative")
    for level, style in ((0.90, ":"), (0.95, "--")):
        k = int(np.searchsorted(curve, level) + 1)
        ax.axhline(level, color="grey", ls=style, lw=0.8)
        ax.annotate(f"{level:.0%}: k = {k}", (k, level), (k + 1.2, level - 0.12),
                    arrowprops={"arrowstyle": "->", "lw": 0.6}, fontsize=8)  # fmt: skip
    ax.set_xlabel("principal components")
    ax.set_ylabel("fraction of variance")
    ax.set_xticks(n)
    ax.set_ylim(0, 1.02)
    ax.set_title("Training split (subjects 1-5, 30 Hz): explained variance", fontsize=10)
    ax.legend(loc="center right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_graph(model: NaturalMotionModel, path: Path) -> Path:
    """The manifold graph drawn at the bases' first two PCA coordinates."""
    g = model.graph
    pos = {i: model.bases[i, :2] for i in g.nodes}
    frames = np.array(model.info.get("basis_frames", [1] * model.n_bases), dtype=float)
    learned = [(u, v) for u, v, d in g.edges(data=True) if not d.get("mst", False)]
    mst = [(u, v) for u, v, d in g.edges(data=True) if d.get("mst", False)]
    counts = np.array([g.edges[e].get("count", 1) for e in learned], dtype=float)
    fig, ax = plt.subplots(figsize=(6.4, 5.2), dpi=110)
    nx.draw_networkx_edges(
        g, pos, edgelist=learned, width=0.4 + 1.2 * np.log1p(counts) / np.log1p(counts.max()),
        edge_color="#6baed6", alpha=0.8, ax=ax,
    )  # fmt: skip
    if mst:
        nx.draw_networkx_edges(g, pos, edgelist=mst, style="dashed", edge_color="#e6550d", ax=ax)
    nx.draw_networkx_nodes(
        g, pos, node_size=60 + 400 * frames / frames.max(), node_color="#08519c", ax=ax
    )
    nx.draw_networkx_labels(g, pos, font_size=6, font_color="white", ax=ax)
    ax.set_xlabel("X1 (deg)")
    ax.set_ylabel("X2 (deg)")
    ax.tick_params(left=True, bottom=True, labelleft=True, labelbottom=True)
    ax.set_title(
        f"Manifold graph: {model.n_bases} bases, {model.edges.shape[0]} manifolds "
        f"(width ~ log transitions{', dashed: connecting links' if mst else ''})",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_bases(model: NaturalMotionModel, path: Path, columns: int = 7) -> Path:
    """Every basis configuration drawn as a small cardboard hand (palm to the camera).

    Uses the hand model's own overlay (:func:`hand.model.overlay.draw_projection`: front faces
    green, back faces red, joints as dots), one tile per basis.
    """
    from hand.model.cardboard import cardboard_hand
    from hand.model.kinematics import ArticulatedModel
    from hand.model.overlay import draw_projection

    hand = ArticulatedModel(cardboard_hand(hand_length=90.0))
    theta = model.to_joint_angles(model.bases)
    # One frame that just holds every basis's hand: project at the origin, then shift.
    pts = hand.project(theta, np.array([0.0, 0.0]), clip=True).quads.reshape(-1, 2)
    lo, hi = pts.min(0) - 4.0, pts.max(0) + 4.0
    shape = (int(np.ceil(hi[1] - lo[1])), int(np.ceil(hi[0] - lo[0])))
    proj = hand.project(theta, -lo, clip=True)
    frames = np.array(model.info.get("basis_frames", [0] * model.n_bases), dtype=float)
    share = frames / max(frames.sum(), 1.0)
    rows = int(np.ceil(model.n_bases / columns))
    fig, axes = plt.subplots(
        rows, columns, figsize=(1.3 * columns, 1.3 * rows * shape[0] / shape[1] + 0.3), dpi=110
    )
    for n, ax in enumerate(np.ravel(axes)):
        ax.set_axis_off()
        if n >= model.n_bases:
            continue
        ax.imshow(draw_projection(None, proj, n, image_shape=shape, upscale=2))
        ax.set_title(f"b{n}  {100 * share[n]:.1f} %", fontsize=7)
    fig.suptitle("Basis configurations of the shipped model (share of training frames)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _cell(s: dict) -> str:
    return f"{s['median']:.1f} / {100 * s['within_5']:.0f} % / {100 * s['within_10']:.0f} %"


def _table(results: dict, split: str) -> str:
    lines = [
        "| bases | M | learned manifolds | nearest basis | nearest manifold, learned graph "
        "| nearest manifold, complete graph | PCA subspace |",
        "|---|---:|---:|---|---|---|---|",
    ]
    for r in results["rows"]:
        name = "k-means" if r["method"] == "kmeans" else "finger states"
        if r["levels"] == 3:
            name += " (3 levels)"
        c = r[split]
        lines.append(
            f"| {name} | {r['M']} | {r['n_edges_learned']} | {_cell(c['basis'])} "
            f"| {_cell(c['manifold_learned'])} | {_cell(c['manifold_complete'])} "
            f"| {_cell(c['subspace'])} |"
        )
    return "\n".join(lines)


def _row(results: dict, method: str, m: int) -> dict:
    return next(r for r in results["rows"] if r["method"] == method and r["M"] == m)


def write_markdown(results: dict, path: Path) -> Path:
    """docs/natural_motion.md: method, the coverage table, the discussion."""
    curve = np.asarray(results["explained_variance_curve"])
    ms = sorted({r["M"] for r in results["rows"]})
    m_ref = 28 if 28 in ms else ms[-1]  # a --quick run has fewer M values
    km, fs = _row(results, "kmeans", m_ref), _row(results, "finger_state", m_ref)
    km64 = _row(results, "kmeans", ms[-1])
    t, tr = km["test"], km["train"]
    clean = results["cleaning"]["train"]
    sp = results["speed"]
    paper = " (the paper's choice)" if m_ref == 28 else ""
    offset_txt = " / ".join(
        f"{v:.0f} (subject {k})" for k, v in results["test_mean_posture_offset_max_deg"].items()
    )
    curve_txt = ", ".join(f"{c:.3f}" for c in curve[:10])
    text = f"""# The natural-motion model on real glove data

Generated by `python benchmarks/manifold_coverage.py` (do not edit by hand).

## Data and cleaning

West & Hogan CyberGlove recordings (A. M. West Jr. & N. Hogan, "Kinematic Hand Synergies
Differ Between Reach-and-Grasp and Functional Object Manipulation"), raw reach-to-grasp trials
with time stamps: subjects 1-5 train the model, subjects 6-7 are the test data. Each trial
is cleaned and the cleaning is counted (`hand.motion.glove_cleaning.CleaningReport`):

* repeated rows - the glove updates slower than its logger, so a whole 23-value packet
  repeats; only the first row of each run is a sample: {clean["n_repeated_rows"]} of
  {clean["n_rows_in"]} training rows ({100 * clean["n_repeated_rows"] / clean["n_rows_in"]:.0f} %)
  are repeats;
* joint limits (`hand.model.joints.JOINT_LIMITS`) - values outside are clipped, counted per joint:
  {clean["n_rows_out_of_limits"]} distinct training rows have at least one value outside,
  mostly ring and middle MCP beyond 120 deg or below -30 deg (glove calibration);
* resampling - linear interpolation between the real samples at
  {results["rate_hz"]:g} Hz: {results["n_train_frames"]} training and
  {results["n_test_frames"]} test frames.

## Configuration space

PCA of the training frames (joint angles in degrees): cumulative explained variance for
1..10 components {curve_txt}. 90 % needs {results["k_for_90"]} components, 95 % needs
{results["k_for_95"]} (the paper reported 7 for 95 % on its own data). The shipped model keeps
k = {results["k"]}.

![explained variance](images/explained_variance.png)

## Does natural motion lie on the manifolds?

For every test frame: the distance, in degrees RMS over the 20 joints after mapping back to
joint angles, to (1) the nearest basis configuration, (2) the nearest manifold segment
(graph learned from training transitions, and the complete graph), (3) the {results["k"]}-D
PCA subspace (the floor of (1) and (2): every basis and segment lies in it). Each cell:
median / share of frames within 5 deg / within 10 deg.

**Test subjects 6-7** ({results["n_test_frames_evaluated"]} frames):

{_table(results, "test")}

**Training subjects 1-5** (in-sample reference):

{_table(results, "train")}

k-means bases cover the test data better than finger-state bases at every M (at M = {m_ref} the
median distance to the learned manifolds is {km["test"]["manifold_learned"]["median"]:.1f}
vs {fs["test"]["manifold_learned"]["median"]:.1f} deg), so the shipped model uses k-means.
The finger-state rule with 2 levels has only 32 states, hence 3 levels (243 states) at
M = 64.

### What it shows

* The claim holds only loosely. With M = {m_ref}{paper} the median test frame is
  {t["manifold_learned"]["median"]:.1f} deg RMS from the union of the learned manifolds;
  {100 * t["manifold_learned"]["within_10"]:.0f} % of the frames are within 10 deg and
  {100 * t["manifold_learned"]["within_5"]:.0f} % within 5 deg. The segments do better than
  the bases alone ({t["basis"]["median"]:.1f} deg, {100 * t["basis"]["within_10"]:.0f} %
  within 10 deg): motion does travel between bases, but not close to the segments.
* The test subjects are harder than the training data in two ways. They lie farther from
  the PCA subspace ({t["subspace"]["median"]:.1f} vs {tr["subspace"]["median"]:.1f} deg median,
  the floor of every other column), and their postures are offset from the training
  subjects' (the mean posture differs from the training mean by up to {offset_txt} deg on
  single joints; gloves are calibrated per wearer). In sample the same model does markedly
  better: training frames are {tr["manifold_learned"]["median"]:.1f} deg from the manifolds
  ({100 * tr["manifold_learned"]["within_10"]:.0f} % within 10 deg,
  {100 * tr["manifold_learned"]["within_5"]:.0f} % within 5 deg).
* More bases help both (M = {km64["M"]}: {km64["test"]["manifold_learned"]["median"]:.1f} deg
  on test, {km64["train"]["manifold_learned"]["median"]:.1f} deg on train), with
  diminishing returns on the test subjects.
* For a tracker this means the manifold proposal is a useful prior, but a tracker must be
  able to leave the manifolds (the defensive random-walk mixture of the proposal) and a new
  user's data sit several degrees off any model learned from others.

### Which graph

The complete graph adds every pair of bases as a segment ({km["n_edges_complete"]} at M = {m_ref},
against {km["n_edges_learned"]} learned). It covers slightly more
({t["manifold_complete"]["median"]:.1f} vs {t["manifold_learned"]["median"]:.1f} deg median,
{100 * t["manifold_complete"]["within_10"]:.0f} vs {100 * t["manifold_learned"]["within_10"]:.0f} %
within 10 deg), but the hand does not travel along most of those extra segments: of the
{km["test_moves"]} moves the test subjects make between nearest bases,
{100 * km["test_moves_on_learned_edges"]:.0f} % are along edges learned from the training
subjects. The learned graph keeps the transitions real trajectories make between nearest
bases (with their counts; shortest links are added if it were disconnected), so a manifold
proposal that switches among the edges at a basis chooses among about
{2 * km["n_edges_learned"] / km["M"]:.0f} plausible moves instead of {km["M"] - 1}. The
shipped model uses the learned graph; `hand.motion.manifolds.complete_graph` builds the other one.

![manifold graph](images/manifold_graph.png)

![basis configurations](images/basis_configurations.png)

## Vectorised queries

Nearest manifold for {sp["n_points"]} points over {sp["n_edges"]} segments: vectorised
{1e3 * sp["vectorised_s"]:.0f} ms, a loop over the segments {1e3 * sp["per_edge_loop_s"]:.0f} ms
(x{sp["speedup_vs_loop"]:.1f}, same run, same machine).

## Reproduce

```
python benchmarks/manifold_coverage.py --json coverage.json   # this page and its plots
HANDSMC_SHARED_DATA=/path/to/real_glove \\
    python -c "import hand.motion.natural_motion as m; m.rebuild_default(None, 'model.json')"
```

The shipped model (`hand/data/{"natural_motion_model.json"}`) was built with the settings
`{ {k: DEFAULT_SETTINGS[k] for k in ("rate_hz", "variance", "n_bases", "basis_method", "graph")} }`
and is reproduced exactly by `hand.motion.natural_motion.rebuild_default`.

A second shipped model, `hand/data/natural_motion_model_k12.json`
(`NaturalMotionModel.shipped("k12")`; `motion_model: {{name: k12}}` in a config), keeps 12
axes (99.3 % of the variance) of the same PCA, with the same settings otherwise
(`rebuild_default(None, 'model.json', name='k12')` reproduces it). The test subjects'
wire-harness hands lie a median 7.5-10.1 degrees RMS off the 8-D subspace and 1.3-1.9 off
the 12-D one; the recommended tracker works in it ([results](results.md)), the paper's
methods in the default.
"""
    path.write_text(text)
    return path


def write_docs(results: dict, docs: Path) -> list[Path]:
    """Write the page and the three plots under ``docs``."""
    docs = Path(docs)
    images = docs / "images"
    images.mkdir(parents=True, exist_ok=True)
    model = NaturalMotionModel.default()
    out = [
        plot_explained_variance(
            np.asarray(results["explained_variance_curve"]), images / IMAGES[0]
        ),  # fmt: skip
        plot_graph(model, images / IMAGES[1]),
        plot_bases(model, images / IMAGES[2]),
        write_markdown(results, docs / "natural_motion.md"),
    ]
    return out
