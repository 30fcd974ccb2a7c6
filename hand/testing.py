"""Reference implementations of the fast paths, for tests and benchmarks: plain loops.

Every vectorised or compiled computation of the package has its straightforward twin here,
sharing no arithmetic with it, only the definitions:

- :func:`project_reference`: :meth:`hand.model.kinematics.ArticulatedModel.project`, pose by
  pose, link by link and joint by joint (rotations from ``scipy.spatial.transform``);
- :func:`render_labels_reference`: :func:`hand.model.render.render_labels`, one
  ``skimage.draw.polygon`` per pose and link composited with a depth buffer;
- :func:`log_likelihood_reference` and the per-term functions: the likelihoods, hypothesis by
  hypothesis;
- :func:`rendered_fixture_frame`: one rendered frame of a shipped fixture trajectory and its
  observation, the scene most likelihood tests start from.

The likelihoods (:mod:`hand.tracking.edge`, :mod:`hand.tracking.silhouette`,
:mod:`hand.tracking.combined`) run in compiled loops over all hypotheses at once
(:mod:`hand.tracking._kernels`). The functions here compute the same definitions the
straightforward way: a plain Python loop over hypotheses, links, lines and points, the
occlusion of each point decided by clipping its line to every occluding patch
(:func:`hand.tracking.occlusion.occludes`), the edge map searched pixel by pixel. They share
no table, gather, pair filter or kernel with the fast paths, only the definitions (the
model's projection, :func:`hand.tracking.edge.line_taps`, the rounding rules), and agree
with them to 1e-9 (tested; in practice to ~1e-12).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter
from scipy.spatial.transform import Rotation
from skimage.draw import polygon as _sk_polygon

from hand.model.cardboard import cardboard_hand
from hand.model.kinematics import ArticulatedModel, Projection
from hand.model.observation import ObservationPipeline
from hand.model.render import DEFAULT_IMAGE_SHAPE, _check, _shape, label_dtype
from hand.model.synthetic import SyntheticRenderer
from hand.motion.fixtures import load_fixture_trajectory
from hand.tracking.combined import CombinedLikelihood
from hand.tracking.edge import _LATERALS, EdgeLikelihood, line_taps
from hand.tracking.occlusion import _image_field, _ProjectedLikelihood, occludes
from hand.tracking.silhouette import SilhouetteLikelihood
from hand.tracking.state_space import StateSpace

__all__ = [
    "project_reference",
    "render_labels_reference",
    "log_likelihood_reference",
    "edge_log_likelihood_reference",
    "silhouette_log_likelihood_reference",
    "combined_log_likelihood_reference",
]


def rendered_fixture_frame(
    name: str, frame: int, pose: np.ndarray, seed: int = 0
) -> tuple[ArticulatedModel, Any, Any, np.ndarray]:
    """A shipped fixture's frame rendered (the default cardboard hand) and observed.

    Parameters
    ----------
    name
        A fixture trajectory (:func:`hand.motion.fixtures.list_fixture_trajectories`).
    frame
        Its frame index.
    pose
        ``(2,)`` image position of the hand.
    seed
        Seed of the renderer's clutter and noise.

    Returns
    -------
    model, space, observation, truth
        The model, its joint space, the frame's observation and the true ``(D,)`` state.
    """
    spec = cardboard_hand()
    model = ArticulatedModel(spec)
    space = StateSpace.joint_space(model.joint_names)
    rng = np.random.default_rng(seed)
    angles = load_fixture_trajectory(name).angles[frame]
    image = SyntheticRenderer(spec, rng=rng).render(angles, pose, rng).image
    obs = ObservationPipeline().process(image)
    truth = space.from_render(angles[None], np.asarray(pose, dtype=float)[None])[0]
    return model, space, obs, truth


def project_reference(
    model: ArticulatedModel, joint_angles: np.ndarray, pose: np.ndarray, *, clip: bool = False
) -> Projection:
    """Straightforward per-pose implementation of :meth:`ArticulatedModel.project`.

    Loops over poses, links and joints in Python; rotations come from
    ``scipy.spatial.transform.Rotation`` and the camera from an explicit 2-D rotation, so
    it shares no arithmetic with the compiled path.

    Parameters
    ----------
    model
        The compiled articulated model.
    joint_angles
        ``(N, J)`` degrees (a single ``(J,)`` row is N = 1).
    pose
        ``(N, 2)`` ``[tx, ty]``, ``(N, 4)`` ``[tx, ty, rotation_rad, scale]`` or ``(N, 6)``
        with ``roll_rad, pitch_rad`` after it; one row is used for all N.
    clip
        Clip the joint angles to the limits first.

    Returns
    -------
    Projection
        What ``model.project(joint_angles, pose, clip=clip)`` computes.
    """
    q = model.clip(joint_angles) if clip else model._angles(joint_angles)
    n, n_links = q.shape[0], model.n_links
    tx, ty, rot, scale, roll, pitch = model._pose(pose, n)
    quads = np.empty((n, n_links, 4, 2))
    base_img = np.empty((n, n_links, 2))
    tip_img = np.empty((n, n_links, 2))
    depth = np.empty((n, n_links))
    facing = np.empty((n, n_links))
    for p in range(n):
        c, s = np.cos(rot[p]), np.sin(rot[p])
        screen = np.array([[c, -s], [s, c]])  # counter-clockwise in a y-up screen
        # the hand turned out of the image plane: about u (roll), then about v (pitch)
        tilt = (
            Rotation.from_euler("y", pitch[p]) * Rotation.from_euler("x", roll[p])
        ).as_matrix()

        def to_image(
            point: np.ndarray, p: int = p, screen: np.ndarray = screen, tilt: np.ndarray = tilt
        ) -> np.ndarray:
            point = tilt @ point
            right_up = screen @ np.array([-point[1], point[0]])  # (x right, y up)
            return np.array([tx[p], ty[p]]) + scale[p] * np.array([right_up[0], -right_up[1]])

        frames: dict[int, np.ndarray] = {}
        origins: dict[int, np.ndarray] = {}
        for i, link in enumerate(model._links):
            parent_frame = np.eye(3) if link.parent < 0 else frames[link.parent]
            parent_origin = np.zeros(3) if link.parent < 0 else origins[link.parent]
            origin = parent_origin + parent_frame @ link.offset
            rest = Rotation.from_euler("z", link.rest_angle, degrees=True).as_matrix()
            frame = parent_frame @ rest
            for joint in link.joints:
                angle = np.radians(q[p, joint.column])
                frame = frame @ Rotation.from_rotvec(joint.axis * angle).as_matrix()
            frames[i], origins[i] = frame, origin
            tip = origin + link.length * frame[:, 0]
            lateral = frame[:, 1]
            corners = [
                origin + link.half_base * lateral,
                origin - link.half_base * lateral,
                tip - link.half_tip * lateral,
                tip + link.half_tip * lateral,
            ]
            quads[p, i] = [to_image(corner) for corner in corners]
            base_img[p, i] = to_image(origin)
            tip_img[p, i] = to_image(tip)
            depth[p, i] = scale[p] * ((tilt @ origin)[2] + (tilt @ tip)[2]) / 2
            facing[p, i] = (tilt @ frame)[2, 2]
    return Projection(
        quads=quads,
        front=facing > 0,
        depth=depth,
        base=base_img,
        tip=tip_img,
        facing=facing,
        link_names=model.link_names,
        end_effectors=model.end_effectors,
    )


def render_labels_reference(
    proj: Projection, image_shape: tuple[int, int] = DEFAULT_IMAGE_SHAPE
) -> np.ndarray:
    """Straightforward per-pose renderer of :func:`hand.model.render.render_labels`.

    One ``skimage.draw.polygon`` per pose and link, composited with a depth buffer. Its
    pixel rule at patch borders is scikit-image's, so a few border pixels may differ from
    :func:`~hand.model.render.render_labels`.

    Parameters
    ----------
    proj
        The projected poses.
    image_shape
        ``(H, W)`` of the label images.

    Returns
    -------
    ndarray
        ``(N, H, W)`` link index per pixel, -1 for background.
    """
    _check(proj)
    height, width = _shape(image_shape)
    n, n_links = proj.depth.shape
    out = np.full((n, height, width), -1, dtype=label_dtype(n_links))
    for p in range(n):
        depth_buffer = np.full((height, width), -np.inf)
        for link in range(n_links):
            quad = proj.quads[p, link]
            rows, cols = _sk_polygon(quad[:, 1], quad[:, 0], shape=(height, width))
            depth = proj.depth[p, link]
            wins = depth_buffer[rows, cols] <= depth  # ties: the later link wins
            out[p, rows[wins], cols[wins]] = link
            depth_buffer[rows[wins], cols[wins]] = depth
    return out


def log_likelihood_reference(likelihood: Any, states: np.ndarray, observation: Any) -> np.ndarray:
    """The reference implementation matching ``likelihood``'s type.

    Parameters
    ----------
    likelihood
        An :class:`~hand.tracking.edge.EdgeLikelihood`,
        :class:`~hand.tracking.silhouette.SilhouetteLikelihood` or
        :class:`~hand.tracking.combined.CombinedLikelihood`.
    states
        ``(N, D)`` states.
    observation
        The observed frame (``edges``, ``silhouette``).

    Returns
    -------
    ndarray
        ``(N,)``: what ``likelihood.log_likelihood(states, observation)`` computes.
    """
    if isinstance(likelihood, EdgeLikelihood):
        return edge_log_likelihood_reference(likelihood, states, observation)
    if isinstance(likelihood, SilhouetteLikelihood):
        return silhouette_log_likelihood_reference(likelihood, states, observation)
    if isinstance(likelihood, CombinedLikelihood):
        return combined_log_likelihood_reference(likelihood, states, observation)
    raise TypeError(f"no reference implementation for {type(likelihood).__name__}")


def edge_log_likelihood_reference(
    likelihood: EdgeLikelihood, states: np.ndarray, observation: Any
) -> np.ndarray:
    """Edge log likelihood ``(N,)``, hypothesis by hypothesis and point by point.

    Loops over hypotheses, sampled links, laterals and points; skips occluded points,
    points outside the image and short laterals, and (``exclusion > 0``) points whose
    orientation and cell an earlier point of the hypothesis holds (a set per hypothesis);
    searches the edge map pixel by pixel along each visible point's line
    (:func:`~hand.tracking.edge.line_taps`).

    Parameters
    ----------
    likelihood
        The edge term whose definition is evaluated.
    states
        ``(N, D)`` states.
    observation
        The observed frame (``edges``).

    Returns
    -------
    ndarray
        ``(N,)`` log likelihoods.
    """
    quads_all, depth_all = _projection(likelihood, states)
    edges = _image_field(observation, "edges").astype(bool)
    h, w = edges.shape
    n_orient, n_samples = likelihood.n_orient, likelihood.n_samples
    step = math.pi / n_orient
    if isinstance(likelihood.clutter, str):  # "auto": the fraction of edge pixels
        clutter = max(int(edges.sum()) / (h * w), 1e-4)
    else:
        clutter = likelihood.clutter
    miss = 1.0 - likelihood.detection
    numerator = likelihood.detection if likelihood.form == "ratio" else 1.0
    gain = numerator / (miss * math.sqrt(2.0 * math.pi) * likelihood.sigma_e * clutter)
    offset = math.log(miss) if likelihood.form == "ratio" else 0.0
    taps: dict[int, tuple[list, list, list]] = {}
    out = np.zeros(quads_all.shape[0])
    for n in range(quads_all.shape[0]):
        quads, depth = quads_all[n], depth_all[n]
        total = 0.0
        held: set[tuple[int, int, int]] = set()  # the exclusion principle's cells
        for link in likelihood.links.tolist():
            for start, end in _LATERALS:
                ax, ay = float(quads[link, start, 0]), float(quads[link, start, 1])
                bx, by = float(quads[link, end, 0]), float(quads[link, end, 1])
                vx, vy = bx - ax, by - ay
                if math.hypot(vx, vy) < likelihood.min_length:
                    continue
                o = int(math.floor(math.atan2(vx, -vy) / step + 0.5)) % n_orient
                if o not in taps:
                    dx, dy, wt = line_taps(o * step, likelihood.window, likelihood.sigma_e)
                    taps[o] = (dx.tolist(), dy.tolist(), wt.tolist())
                start_weights = [1.0 if c == start else 0.0 for c in range(4)]
                end_weights = [1.0 if c == end else 0.0 for c in range(4)]
                intervals = _occluding_intervals(start_weights, end_weights, quads, depth, link)
                ranges = _point_ranges(intervals, n_samples)
                for k in range(n_samples):
                    f = (k + 0.5) / n_samples
                    x, y = (1.0 - f) * ax + f * bx, (1.0 - f) * ay + f * by
                    px, py = math.floor(x + 0.5), math.floor(y + 0.5)
                    if not (0 <= px < w and 0 <= py < h):
                        continue
                    if any(k_lo <= k <= k_hi for k_lo, k_hi in ranges):
                        continue  # occluded
                    if likelihood.exclusion:
                        cell = (o, py // likelihood.exclusion, px // likelihood.exclusion)
                        if cell in held:
                            continue
                        held.add(cell)
                    response = 0.0
                    for ox, oy, weight in zip(*taps[o], strict=True):
                        qx, qy = px + ox, py + oy
                        if 0 <= qx < w and 0 <= qy < h and edges[qy, qx]:
                            response += weight
                    total += offset + math.log1p(gain * response)
        out[n] = total
    return out


def silhouette_log_likelihood_reference(
    likelihood: SilhouetteLikelihood, states: np.ndarray, observation: Any
) -> np.ndarray:
    """Silhouette log likelihood ``(N,)``, hypothesis by hypothesis and point by point.

    Each patch's midpoint grid in its bilinear parameters, each visible in-image point
    weighted by the area element ``|det dP/d(u, v)| / G`` at it; the silhouette read raw
    (``mode="area"``) or smoothed over the whole image.

    Parameters
    ----------
    likelihood
        The silhouette term whose definition is evaluated.
    states
        ``(N, D)`` states.
    observation
        The observed frame (``silhouette``).

    Returns
    -------
    ndarray
        ``(N,)`` log likelihoods.
    """
    quads_all, depth_all = _projection(likelihood, states)
    mask = np.asarray(_image_field(observation, "silhouette"), dtype=bool)
    image_area = float(np.count_nonzero(mask))
    if likelihood.mode != "area" and likelihood.blur > 0:
        image = gaussian_filter(mask.astype(float), likelihood.blur, mode="constant")
    else:
        image = mask.astype(float)
    h, w = image.shape
    nu, nv = likelihood.grid
    out = np.zeros(quads_all.shape[0])
    for n in range(quads_all.shape[0]):
        quads, depth = quads_all[n], depth_all[n]
        area = overlap = 0.0
        for link in range(quads.shape[0]):
            c = [(float(quads[link, i, 0]), float(quads[link, i, 1])) for i in range(4)]
            for j in range(nv):
                v = (j + 0.5) / nv
                row_start = [1 - v, v, 0.0, 0.0]  # the grid row from u = 0 to u = 1
                row_end = [0.0, 0.0, v, 1 - v]
                intervals = _occluding_intervals(row_start, row_end, quads, depth, link)
                ranges = _point_ranges(intervals, nu)
                for i in range(nu):
                    u = (i + 0.5) / nu
                    # P(u, v) = (1-u)((1-v) c0 + v c1) + u((1-v) c3 + v c2), as corner weights
                    corner = [(1 - u) * (1 - v), (1 - u) * v, u * v, u * (1 - v)]
                    x = corner[0] * c[0][0] + corner[1] * c[1][0] + corner[2] * c[2][0]
                    x += corner[3] * c[3][0]
                    y = corner[0] * c[0][1] + corner[1] * c[1][1] + corner[2] * c[2][1]
                    y += corner[3] * c[3][1]
                    px, py = math.floor(x + 0.5), math.floor(y + 0.5)
                    if not (0 <= px < w and 0 <= py < h):
                        continue
                    if any(k_lo <= i <= k_hi for k_lo, k_hi in ranges):
                        continue  # occluded
                    du = [(1 - v) * (c[3][a] - c[0][a]) + v * (c[2][a] - c[1][a]) for a in (0, 1)]
                    dv = [(1 - u) * (c[1][a] - c[0][a]) + u * (c[2][a] - c[3][a]) for a in (0, 1)]
                    weight = abs(du[0] * dv[1] - du[1] * dv[0]) / (nu * nv)
                    area += weight
                    overlap += weight * float(image[py, px])
        if likelihood.mode == "area":
            out[n] = -((image_area - area) ** 2) / (2.0 * likelihood.sigma_a**2)
        elif likelihood.mode == "overlap":
            discrepancy = area + image_area - 2.0 * overlap
            out[n] = -(discrepancy**2) / (2.0 * likelihood.sigma_a**2)
        else:
            out[n] = -likelihood.pixel_cost * (area + image_area - 2.0 * overlap)
    return out


def combined_log_likelihood_reference(
    likelihood: CombinedLikelihood, states: np.ndarray, observation: Any
) -> np.ndarray:
    """``sum_i w_i log p_i / T`` plus the state prior, from the terms' references.

    Parameters
    ----------
    likelihood
        The combination whose definition is evaluated.
    states
        ``(N, D)`` states.
    observation
        The observed frame.

    Returns
    -------
    ndarray
        ``(N,)`` log likelihoods.
    """
    total = np.zeros(np.asarray(states).shape[0])
    for term, weight in likelihood.terms:
        if weight:
            total += weight * log_likelihood_reference(term, states, observation)
    total /= likelihood.temperature
    if likelihood.prior is not None:
        total += likelihood.prior.log_density(np.asarray(states, dtype=float))
    return total


# ---------------------------------------------------------------------------- helpers
def _projection(likelihood: _ProjectedLikelihood, states: np.ndarray) -> tuple:
    """``quads (N, L, 4, 2)`` and ``depth (N, L)`` of the states (the model's projection)."""
    theta, pose = likelihood.state_space.to_render(states)
    proj = likelihood.model.project(theta, pose, clip=likelihood.clip_joints)
    return np.asarray(proj.quads, dtype=float), np.asarray(proj.depth, dtype=float)


def _clip_interval(
    quad: np.ndarray, occluder: np.ndarray, start_weights: list, end_weights: list
) -> tuple[float, float, bool]:
    """Clip one line of patch ``quad`` to the convex patch ``occluder`` (Cyrus-Beck).

    ``quad, occluder (4, 2)``; the line runs from ``sum_c start_weights[c] quad[c]`` to
    ``sum_c end_weights[c] quad[c]``. Returns ``(lo, hi, empty)``: the fractions of the line
    strictly inside ``occluder`` form the open interval ``(lo, hi)``.
    """
    xs = [float(v) for v in occluder[:, 0]]
    ys = [float(v) for v in occluder[:, 1]]
    area2 = 0.0
    for c in range(4):
        area2 += xs[c] * ys[(c + 1) % 4] - xs[(c + 1) % 4] * ys[c]
    orientation = 1.0 if area2 > 0 else (-1.0 if area2 < 0 else 0.0)
    lo, hi, empty = 0.0, 1.0, False
    for e in range(4):
        ex, ey = xs[(e + 1) % 4] - xs[e], ys[(e + 1) % 4] - ys[e]
        # the edge function coef_x x + coef_y y + coef_1 (positive inside the occluder)
        coef_x, coef_y = -ey * orientation, ex * orientation
        coef_1 = (ey * xs[e] - ex * ys[e]) * orientation
        at_corner = [coef_x * float(quad[c, 0]) + coef_y * float(quad[c, 1]) + coef_1
                     for c in range(4)]  # fmt: skip
        at_start = sum(start_weights[c] * at_corner[c] for c in range(4))
        at_end = sum(end_weights[c] * at_corner[c] for c in range(4))
        slope = at_end - at_start
        if slope > 0:
            lo = max(lo, -at_start / slope)
        elif slope < 0:
            hi = min(hi, -at_start / slope)
        elif at_start <= 0:
            empty = True
    return lo, hi, empty


def _occluding_intervals(
    start_weights: list, end_weights: list, quads: np.ndarray, depth: np.ndarray, link: int
) -> list[tuple[float, float]]:
    """The open intervals of one line of ``link`` inside each patch that occludes it."""
    out = []
    for other in range(quads.shape[0]):
        if other != link and occludes(depth, link, other):
            lo, hi, empty = _clip_interval(quads[link], quads[other], start_weights, end_weights)
            if not empty:
                out.append((lo, hi))
    return out


def _point_ranges(intervals: list[tuple[float, float]], n: int) -> list[tuple[int, int]]:
    """Index ranges ``k_lo..k_hi`` of the points ``(k + 0.5) / n`` inside each interval."""
    out = []
    for lo, hi in intervals:
        k_lo = max(math.floor(lo * n - 0.5) + 1.0, 0.0)
        k_hi = min(math.ceil(hi * n - 0.5) - 1.0, n - 1.0)
        out.append((int(k_lo), int(k_hi)))
    return out
