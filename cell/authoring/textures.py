"""Procedural, seeded, non-repeating textures for the cell's surfaces.

Every texture is drawn from its own ``numpy.random.Generator``, so no two surfaces share
a pattern and the same seed gives the same image. Feature matching needs this: with tiled
textures photogrammetry registers views at wrong places (see DESIGN.md).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

RGB = tuple[float, float, float]


def fractal_noise(shape: tuple[int, int], rng: np.random.Generator, octaves: int = 6,
                  base_period_px: float = 256.0, persistence: float = 0.55) -> np.ndarray:
    """Fractal value noise in [0, 1], shape (H, W); no period, so nothing repeats."""
    h, w = shape
    total = np.zeros(shape)
    amplitude, weight = 1.0, 0.0
    period = base_period_px
    for _ in range(octaves):
        gh, gw = int(np.ceil(h / period)) + 2, int(np.ceil(w / period)) + 2
        grid = rng.random((gh, gw))
        # cubic spline zoom of a random lattice: smooth, band-limited at this octave's period
        layer = ndimage.zoom(grid, (h / (gh - 2), w / (gw - 2)), order=3)[:h, :w]
        total += amplitude * layer
        weight += amplitude
        amplitude *= persistence
        period = max(period / 2.0, 1.5)
    total /= weight
    lo, hi = np.percentile(total, [0.5, 99.5])
    return np.clip((total - lo) / max(hi - lo, 1e-9), 0.0, 1.0)


def _to_uint8(rgb: np.ndarray) -> np.ndarray:
    return (np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def _tint(value: np.ndarray, dark: RGB, light: RGB) -> np.ndarray:
    dark_a, light_a = np.asarray(dark), np.asarray(light)
    return dark_a + value[..., None] * (light_a - dark_a)


def scratches(shape: tuple[int, int], rng: np.random.Generator, count: int,
              max_length_px: float, main_angle_rad: float | None = None) -> np.ndarray:
    """Thin bright scratch lines as an intensity map in [0, 1], shape (H, W)."""
    h, w = shape
    out = np.zeros(shape)
    for _ in range(count):
        angle = (rng.uniform(0, np.pi) if main_angle_rad is None
                 else main_angle_rad + rng.normal(0.0, 0.15))
        length = rng.uniform(0.1, 1.0) * max_length_px
        x0, y0 = rng.uniform(0, w), rng.uniform(0, h)
        n = max(int(length), 2)
        t = np.linspace(0.0, 1.0, n)
        xs = np.clip((x0 + t * length * np.cos(angle)).astype(int), 0, w - 1)
        ys = np.clip((y0 + t * length * np.sin(angle)).astype(int), 0, h - 1)
        out[ys, xs] = np.maximum(out[ys, xs], rng.uniform(0.3, 1.0))
    return ndimage.gaussian_filter(out, 0.6) * 2.0


def mill_scale_steel(shape: tuple[int, int], rng: np.random.Generator,
                     texels_per_m: float) -> np.ndarray:
    """Hot-rolled steel with blotchy blue-grey mill scale and scratches, uint8 (H, W, 3)."""
    blotches = fractal_noise(shape, rng, base_period_px=0.06 * texels_per_m)
    grain = fractal_noise(shape, rng, octaves=3, base_period_px=0.004 * texels_per_m)
    scale = _tint(0.65 * blotches + 0.35 * grain, (0.16, 0.17, 0.19), (0.48, 0.50, 0.53))
    # patches where the scale has flaked off show brighter bare metal
    flaked = ndimage.gaussian_filter((fractal_noise(shape, rng, base_period_px=0.03 * texels_per_m) > 0.78)
                                     .astype(float), 1.5)
    bare = _tint(grain, (0.55, 0.56, 0.57), (0.72, 0.73, 0.74))
    rgb = scale * (1 - flaked[..., None]) + bare * flaked[..., None]
    lines = scratches(shape, rng, count=int(shape[0] * shape[1] / 6000), max_length_px=0.05 * texels_per_m)
    return _to_uint8(rgb + 0.35 * lines[..., None])


def heat_tint(distance_m: np.ndarray, reach_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Temper colours beside a weld: (rgb (..., 3), blend weight (...)) for a distance from the toe.

    The sequence straw, brown, purple, blue follows the oxide colours of steel as the peak
    temperature falls with the distance from the fusion line.
    """
    colours = np.array([[0.35, 0.30, 0.35], [0.25, 0.28, 0.55], [0.45, 0.25, 0.40],
                        [0.55, 0.38, 0.22], [0.75, 0.65, 0.40]])
    t = np.clip(distance_m / reach_m, 0.0, 1.0) * (len(colours) - 1)
    i = np.minimum(t.astype(int), len(colours) - 2)
    f = (t - i)[..., None]
    rgb = colours[i] * (1 - f) + colours[i + 1] * f
    weight = np.clip(1.0 - distance_m / reach_m, 0.0, 1.0) ** 0.7 * 0.75
    return rgb, weight


def weld_bead(shape: tuple[int, int], rng: np.random.Generator, ripple_phase: np.ndarray) -> np.ndarray:
    """Weld metal: bright grey with dark ripple crescents and oxide, uint8 (H, W, 3).

    ``ripple_phase`` (H, W) is the ripple phase in radians at every texel, shared with the
    bead geometry so that shading and shape agree. Rows run across the bead, columns along it.
    """
    ripple = 0.5 + 0.5 * np.cos(ripple_phase)
    oxide = fractal_noise(shape, rng, octaves=4, base_period_px=max(shape[0], 8))
    base = _tint(0.6 * ripple + 0.4 * fractal_noise(shape, rng, octaves=3, base_period_px=8), (0.30, 0.29, 0.28),
                 (0.70, 0.69, 0.66))
    golden = np.array([0.55, 0.45, 0.30])
    rgb = base * (1 - 0.35 * oxide[..., None]) + golden * 0.35 * oxide[..., None]
    return _to_uint8(rgb)


def table_top(shape: tuple[int, int], rng: np.random.Generator, texels_per_m: float) -> np.ndarray:
    """A worn steel welding-table top: dark plate, grinding marks, spatter, chalk, uint8 (H, W, 3)."""
    wear = fractal_noise(shape, rng, base_period_px=0.15 * texels_per_m)
    fine = fractal_noise(shape, rng, octaves=4, base_period_px=0.01 * texels_per_m)
    rgb = _tint(0.6 * wear + 0.4 * fine, (0.10, 0.10, 0.11), (0.40, 0.39, 0.38))
    grind = scratches(shape, rng, count=int(shape[0] * shape[1] / 400), max_length_px=0.04 * texels_per_m)
    rgb += 0.25 * grind[..., None]
    h, w = shape
    n_spatter = int(h * w / 800)
    ys, xs = rng.integers(0, h, n_spatter), rng.integers(0, w, n_spatter)
    spatter = np.zeros(shape)
    spatter[ys, xs] = rng.uniform(0.4, 1.0, n_spatter)
    rgb -= 0.3 * ndimage.gaussian_filter(spatter, 0.8)[..., None] * 3
    return _to_uint8(rgb)
