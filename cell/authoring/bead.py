"""A weld bead generated along a seam from the two faces it joins, with seeded variation.

The cross-section spans from a toe on one face to a toe on the other. Its face is a curve
that bulges out of the chord between the toes towards the air: by the convexity over a
fillet's chord, by the crown over a flush joint's surface (or an outside corner's edge).
Legs, crown, meander and ripples vary along the seam from one seeded generator; open seams
start and stop in craters. The bead's crown line is the seam a scene stores.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.authoring.joint_sections import JointSections, SeamPath
from cell.authoring.meshio import TexturedMesh

FLUSH_OPENING_RAD = np.deg2rad(150.0)  # faces opening wider than this take a butt bead's crown


@dataclass(frozen=True)
class BeadSpec:
    """Bead dimensions in metres; variation amplitudes are peak values along the seam.

    leg_m is how far the bead reaches along each face from the joint line: a fillet's leg
    (ISO 2553 'z'), half a butt bead's width. crown_m is how far the face stands out: above
    the chord for a fillet (its convexity), above the surface for a butt bead.
    """

    fillet_leg_m: float = 0.006
    fillet_convexity_m: float = 0.0008
    butt_half_width_m: float = 0.004
    butt_crown_m: float = 0.0018
    leg_variation: float = 0.10  # share of the leg
    crown_variation: float = 0.15  # share of the crown
    meander_m: float = 0.0003  # sideways wander of the bead centre
    ripple_pitch_m: float = 0.0015
    ripple_amplitude_m: float = 0.00011
    toe_sink_m: float = 0.0002  # the toes dip under the faces so no gap shows
    crater_m: float = 0.006  # an open bead shrinks over this length at its start and stop
    across_samples: int = 25

    def __post_init__(self) -> None:
        for name in ("fillet_leg_m", "butt_half_width_m", "ripple_pitch_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"BeadSpec.{name} must be positive, got {getattr(self, name)}")
        if not 0 <= self.leg_variation < 0.5 or not 0 <= self.crown_variation < 0.9:
            raise ValueError("BeadSpec variations are shares: leg_variation in [0, 0.5), crown_variation in [0, 0.9)")


def smooth_random(rng: np.random.Generator, s_m: np.ndarray, period_m: float, length_m: float,
                  closed: bool) -> np.ndarray:
    """A smooth random function of arc length in [-1, 1]: a few Fourier terms, periodic on loops."""
    span = max(length_m, 1e-9) * (1.0 if closed else 2.0)  # an open seam uses half a period's freedom
    n_terms = max(int(span / period_m), 1)
    k = np.arange(1, n_terms + 1)
    amp = rng.normal(size=(2, n_terms)) / k
    phase = 2 * np.pi * s_m[:, None] * k / span
    f = (amp[0] * np.cos(phase) + amp[1] * np.sin(phase)).sum(axis=1)
    return f / max(np.abs(f).max(), 1e-12)


@dataclass(frozen=True)
class Bead:
    """The bead as cross-section rings, metres, workpiece frame.

    top_m: (S, U, 3) the bead face from toe a to toe b, its outer columns sunk under the faces;
    root_m: (S, 3) the ring's closing point inside the part; crown_m: (S, 3) the seam;
    ripple_phase: (S, U) radians, shared by shape and texture; closed: the bead is a loop;
    toes_m: (S, 2, 3) where the bead meets face a and face b (heat tint starts there).
    """

    top_m: np.ndarray
    root_m: np.ndarray
    crown_m: np.ndarray
    ripple_phase: np.ndarray
    toes_m: np.ndarray
    closed: bool

    @property
    def width_m(self) -> np.ndarray:
        """(S,) toe-to-toe width."""
        return np.linalg.norm(self.toes_m[:, 1] - self.toes_m[:, 0], axis=1)


FACE_SHARE = 0.9
"""The most of a face's extent (see JointSections) a leg may cover."""


def build_bead(seam: SeamPath, joint: JointSections, spec: BeadSpec, rng: np.random.Generator) -> Bead:
    """The bead along ``seam`` over the faces ``joint`` found there."""
    s = seam.arc_length_m
    length = seam.length_m
    flush = joint.opening_rad > FLUSH_OPENING_RAD
    leg0 = np.where(flush, spec.butt_half_width_m, spec.fillet_leg_m)
    crown0 = np.where(flush, spec.butt_crown_m, spec.fillet_convexity_m)
    if seam.closed:
        size = np.ones_like(s)
    else:
        # craters: the bead shrinks towards its ends, never to nothing (the arc stops on a puddle)
        to_end = np.minimum(s, s[-1] - s)
        size = np.maximum(np.clip(to_end / spec.crater_m, 0.0, 1.0) ** 0.5, 0.15)
    leg = leg0 * (1 + spec.leg_variation * smooth_random(rng, s, 0.05, length, seam.closed)) * size
    crown = crown0 * (1 + spec.crown_variation * smooth_random(rng, s, 0.03, length, seam.closed)) * size
    meander = spec.meander_m * smooth_random(rng, s, 0.04, length, seam.closed) * size
    # a leg ends short of its face's far edge (a lap joint's upper plate edge is as high as the
    # plate is thick): beyond it the bead would stand in the air over the corner
    leg_a = np.minimum(leg + meander, FACE_SHARE * joint.extent_a_m)
    leg_b = np.minimum(leg - meander, FACE_SHARE * joint.extent_b_m)

    p = joint.joint_m
    m = joint.air_direction
    toe_a = p + leg_a[:, None] * joint.along_a
    toe_b = p + leg_b[:, None] * joint.along_b
    chord_mid = 0.5 * (toe_a + toe_b)
    # the crown stands over whichever is farther out: the chord (fillet) or the joint line (flush, outside corner)
    lift = np.maximum(np.einsum("ij,ij->i", p - chord_mid, m), 0.0) + crown
    crown_point = chord_mid + lift[:, None] * m
    control = 2 * crown_point - chord_mid  # quadratic Bezier through both toes and the crown point

    xi = np.linspace(-1.0, 1.0, spec.across_samples)
    f = 0.5 * (xi + 1.0)[None, :, None]
    face = ((1 - f) ** 2 * toe_a[:, None] + 2 * f * (1 - f) * control[:, None] + f**2 * toe_b[:, None])
    inside = np.clip(1.0 - xi**2, 0.0, None)[None, :]
    # crescent ripples: the solidification front lags towards the toes
    ripple_phase = 2 * np.pi * (s[:, None] + 0.5 * leg[:, None] * xi[None, :] ** 2) / spec.ripple_pitch_m
    face = face + (spec.ripple_amplitude_m * inside * np.cos(ripple_phase))[..., None] * m[:, None]
    sunk_a = p + 1.08 * leg_a[:, None] * joint.along_a - spec.toe_sink_m * joint.normal_a
    sunk_b = p + 1.08 * leg_b[:, None] * joint.along_b - spec.toe_sink_m * joint.normal_b
    top = np.concatenate([sunk_a[:, None], face, sunk_b[:, None]], axis=1)
    phase = np.concatenate([ripple_phase[:, :1], ripple_phase, ripple_phase[:, -1:]], axis=1)
    root = p - 2 * spec.toe_sink_m * m
    mid = spec.across_samples // 2
    return Bead(top_m=top, root_m=root, crown_m=face[:, mid], ripple_phase=phase,
                toes_m=np.stack([toe_a, toe_b], axis=1), closed=seam.closed)


def bead_mesh(bead: Bead) -> TexturedMesh:
    """A closed tube of cross-section rings (face, then the root inside the part), capped at
    the ends of an open bead; texture columns run along the bead, rows across it."""
    n_s, n_u = bead.ripple_phase.shape
    rows = n_s + 1 if bead.closed else n_s  # a loop repeats its first ring so u can run from 0 to 1
    top = np.concatenate([bead.top_m, bead.top_m[:1]]) if bead.closed else bead.top_m
    root = np.concatenate([bead.root_m, bead.root_m[:1]]) if bead.closed else bead.root_m
    ring = n_u + 1
    vertices = np.concatenate([top, root[:, None]], axis=1).reshape(-1, 3)
    u = np.repeat(np.linspace(0.0, 1.0, rows), ring)
    v = np.tile(np.concatenate([np.linspace(0.0, 1.0, n_u), [0.5]]), rows)
    uv = np.stack([u, v], axis=1)
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(ring), indexing="ij")
    a = (r * ring + c).ravel()
    b = (r * ring + (c + 1) % ring).ravel()
    faces = [np.stack([a, b, b + ring], 1), np.stack([a, b + ring, a + ring], 1)]
    if not bead.closed:
        # caps: fans from each end ring's centre
        centres = np.stack([vertices[:ring].mean(axis=0), vertices[-ring:].mean(axis=0)])
        first = len(vertices)
        vertices = np.concatenate([vertices, centres])
        uv = np.concatenate([uv, [[0.0, 0.5], [1.0, 0.5]]])
        k = np.arange(ring)
        faces.append(np.stack([np.full(ring, first), (k + 1) % ring, k], 1))
        last = (rows - 1) * ring
        faces.append(np.stack([np.full(ring, first + 1), last + k, last + (k + 1) % ring], 1))
    mesh = TexturedMesh(vertices, uv, np.concatenate(faces))
    return mesh if mesh.volume_m3() > 0 else TexturedMesh(mesh.vertices_m, mesh.uv, mesh.faces[:, ::-1])
