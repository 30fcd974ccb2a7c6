"""Render joint-angle trajectories to camera frames with :mod:`hand.model.synthetic`."""

from __future__ import annotations

from typing import Any

import numpy as np

from experiments.config import ObjectConfig, RenderConfig
from hand.model.synthetic import SyntheticRenderer, clutter_background

__all__ = ["render_sequence", "render_rngs"]


def render_rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent generators for the scene (background, mismatch) and the per-frame noise."""
    scene, noise = np.random.SeedSequence([int(seed), 0xC0FFEE]).spawn(2)
    return np.random.default_rng(scene), np.random.default_rng(noise)


def render_sequence(
    obj: ObjectConfig, spec: Any, angles: np.ndarray, poses: np.ndarray, render: RenderConfig
) -> np.ndarray:
    """``(T, H, W, 3)`` uint8 frames of ``spec`` at ``angles (T, J)`` and ``poses (T, 2|4)``.

    The background (``render.clutter`` shapes), the proportion mismatch and the sensor noise
    are drawn from ``render.seed`` alone, so a sequence is the same in every run.
    """
    scene_rng, noise_rng = render_rngs(render.seed)
    shape = (render.height, render.width)
    background = clutter_background(shape, scene_rng, n_shapes=render.clutter)
    renderer = SyntheticRenderer(
        spec,
        shape,
        rng=scene_rng,
        background=background,
        mismatch=render.mismatch,
        noise_sigma=render.noise,
        blur_sigma=render.blur,
        supersample=render.supersample,
    )
    return renderer.render_sequence(angles, poses, noise_rng).images
