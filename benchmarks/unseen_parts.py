"""Parts of kinds no part family makes, to try the whole chain on what it never saw: each part's
mesh and weld drawing (mm), ready for `cell scene new --part part.stl --seam seam.csv`.

    python benchmarks/unseen_parts.py OUT          # OUT/tilted_pipe/, OUT/gusset/, ... one folder a part
    cell scene new --part OUT/gusset/part.stl --seam OUT/gusset/seam.csv --out scenes_new/gusset
    cell episode --preset ci --scene scenes_new/gusset --out runs/gusset

- tilted_pipe: a pipe of 60 mm (5 mm wall) leaning 30 deg from the vertical on a plate, filleted
  round its foot: one closed elliptical seam whose corner opens from 60 deg (under the overhang)
  to 120 deg.
- gusset: a web on a plate filleted both sides, stiffened by a snipped triangular gusset filleted
  to both on both faces: six open seams, the gusset's four short ones at right angles to the
  web's two, which pass under the snip.
- reducer_column: a pipe of 76 mm standing on a plate, filleted round its foot, a cone reducing
  it to 50 mm and a pipe of 50 mm on top, butt-welded: three horizontal rings, two of them butt
  welds between parents 18 deg apart.
- square_column: a rectangular hollow section of 80 x 60 mm (8 mm corners, 5 mm wall) standing
  on a plate, filleted round its foot: one closed seam, four straight sides and four tight bends.
- box_corner: two walls standing on a plate, meeting at a right angle: two floor fillets and the
  one up the walls' inside corner, three open seams meeting at one node.
- crossed_webs: two webs crossing on a plate, a fillet round each of the four inside corners:
  four L-shaped seams, each bending at right angles between two walls 50 mm tall.
- ribbed_panel: three ribs 50 mm apart standing on a plate, filleted both sides: six parallel
  seams, each rib hiding its neighbour's near fillet from the low views.
- mitred_elbow: a pipe of 60 mm (5 mm wall) standing on a plate, filleted round its foot, turned
  through 90 deg by a mitre 80 mm up: a closed ring on the plate and a closed elliptical butt
  seam in a 45 deg plane whose parents meet at 90 deg, convex on the bend's outside and concave
  under the leg on its inside.
- s_web: a web 45 mm tall bent to an S in plan (one period of a sine, 20 mm either way over 160
  mm) standing on a plate, filleted both sides: two S-shaped seams, each bending both ways, the
  web hiding each from the views on the other side.
- lateral: a branch pipe of 48 mm (4 mm wall) set on a header pipe of 80 mm lying on the table,
  leaning 45 deg along it, filleted round its foot: one closed saddle seam whose corner opens
  from about 45 deg (where the branch leans over the header) to about 135 deg.

docs/experiments.md ("Parts no family makes") has what the ci episode made of them.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh


def _box(size_mm: tuple[float, float, float], centre_mm: tuple[float, float, float]) -> trimesh.Trimesh:
    box = trimesh.creation.box(size_mm)
    box.apply_translation(centre_mm)
    return box


def _above_table(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.intersection([mesh, _box((1000.0, 1000.0, 500.0), (0.0, 0.0, 250.0))], engine="manifold")


def tilted_pipe(tilt_deg: float = 30.0, outer_mm: float = 30.0, inner_mm: float = 25.0, length_mm: float = 100.0,
                plate_mm: float = 8.0) -> tuple[trimesh.Trimesh, list[np.ndarray]]:
    tilt = np.radians(tilt_deg)
    tube = trimesh.creation.annulus(r_min=inner_mm, r_max=outer_mm, height=length_mm + 40.0, sections=128)
    tube.apply_translation([0.0, 0.0, (length_mm + 40.0) / 2 - 30.0])  # its foot sunk into the plate
    tube.apply_transform(trimesh.transformations.rotation_matrix(tilt, [0.0, 1.0, 0.0]))
    tube.apply_translation([0.0, 0.0, plate_mm])
    part = _above_table(trimesh.boolean.union([_box((180.0, 140.0, plate_mm), (0.0, 0.0, plate_mm / 2)), tube],
                                              engine="manifold"))
    # the joint line: where the pipe's outer wall meets the plate's top, an ellipse
    axis, across = np.array([np.sin(tilt), 0.0, np.cos(tilt)]), np.array([np.cos(tilt), 0.0, -np.sin(tilt)])
    phi = np.linspace(0.0, 2 * np.pi, 181)[:, None]
    seam = (np.array([0.0, 0.0, plate_mm]) + outer_mm * np.tan(tilt) * np.cos(phi) * axis
            + outer_mm * (np.cos(phi) * across + np.sin(phi) * np.array([0.0, 1.0, 0.0])))
    seam[-1] = seam[0]  # closed: the last point is the first
    return part, [seam]


def gusset(plate_mm: float = 8.0, web_mm: float = 8.0, snip_mm: float = 12.0, leg_mm: float = 50.0
           ) -> tuple[trimesh.Trimesh, list[np.ndarray]]:
    half = web_mm / 2
    web = _box((180.0, web_mm, 80.0), (0.0, 0.0, plate_mm + 40.0))
    # the gusset in the y-z plane against the web's +y face, its corner snipped: convex, so a hull;
    # set 0.01 mm into the web and the plate so that the union is one body
    yz = np.array([(half + snip_mm, plate_mm), (half + leg_mm, plate_mm), (half, plate_mm + leg_mm),
                   (half, plate_mm + snip_mm)]) - 0.01
    stiffener = trimesh.convex.convex_hull(np.vstack([np.column_stack([np.full(4, x), yz]) for x in (-half, half)]))
    part = trimesh.boolean.union([_box((200.0, 150.0, plate_mm), (0.0, 0.0, plate_mm / 2)), web, stiffener],
                                 engine="manifold")
    x = np.arange(-88.0, 88.1, 2.0)
    seams = [np.column_stack([x, np.full_like(x, half), np.full_like(x, plate_mm)]),
             np.column_stack([x[::-1], np.full_like(x, -half), np.full_like(x, plate_mm)])]
    along = np.arange(snip_mm + 1.0, leg_mm - 3.9, 1.0)  # stopping short of the gusset's sloping edge
    for side in (half, -half):
        seams.append(np.column_stack([np.full_like(along, side), half + along, np.full_like(along, plate_mm)]))
        seams.append(np.column_stack([np.full_like(along, side), np.full_like(along, half), plate_mm + along]))
    return part, seams


def reducer_column(plate_mm: float = 8.0, wall_mm: float = 4.0) -> tuple[trimesh.Trimesh, list[np.ndarray]]:
    # (radius, height) of the outer wall: a pipe of 76 mm, a cone down to 50 mm, a pipe of 50 mm
    outer = np.array([(38.0, plate_mm - 5.0), (38.0, 68.0), (25.0, 108.0), (25.0, 148.0)])
    inner = outer[::-1] - [wall_mm, 0.0]
    # up the outer wall and down the inner, closed: counterclockwise in (radius, height), so the
    # revolved faces face outwards
    column = trimesh.creation.revolve(np.vstack([outer, inner, outer[:1]]), sections=128)
    part = trimesh.boolean.union([_box((160.0, 160.0, plate_mm), (0.0, 0.0, plate_mm / 2)), column],
                                 engine="manifold")
    phi = np.linspace(0.0, 2 * np.pi, 181)[:, None]
    rings = [(38.0, plate_mm), (38.0, 68.0), (25.0, 108.0)]  # the foot's fillet, then two girth butt welds
    seams = [np.hstack([r * np.cos(phi), r * np.sin(phi), np.full_like(phi, z)]) for r, z in rings]
    for seam in seams:
        seam[-1] = seam[0]
    return part, seams


def _rounded_prism(x_mm: float, y_mm: float, radius_mm: float, z0_mm: float, z1_mm: float) -> trimesh.Trimesh:
    """A prism of rounded-rectangle section (x_mm by y_mm, corners of radius_mm) from z0_mm to z1_mm."""
    height, middle = z1_mm - z0_mm, (z0_mm + z1_mm) / 2
    pieces = [_box((x_mm - 2 * radius_mm, y_mm, height), (0.0, 0.0, middle)),
              _box((x_mm, y_mm - 2 * radius_mm, height), (0.0, 0.0, middle))]
    for sx in (-1, 1):
        for sy in (-1, 1):
            corner = trimesh.creation.cylinder(radius=radius_mm, height=height, sections=64)
            corner.apply_translation([sx * (x_mm / 2 - radius_mm), sy * (y_mm / 2 - radius_mm), middle])
            pieces.append(corner)
    return trimesh.boolean.union(pieces, engine="manifold")


def square_column(plate_mm: float = 8.0, x_mm: float = 80.0, y_mm: float = 60.0, radius_mm: float = 8.0,
                  wall_mm: float = 5.0, height_mm: float = 100.0) -> tuple[trimesh.Trimesh, list[np.ndarray]]:
    outer = _rounded_prism(x_mm, y_mm, radius_mm, plate_mm - 5.0, plate_mm + height_mm)
    inner = _rounded_prism(x_mm - 2 * wall_mm, y_mm - 2 * wall_mm, radius_mm - wall_mm, plate_mm - 10.0,
                           plate_mm + height_mm + 5.0)
    section = trimesh.boolean.difference([outer, inner], engine="manifold")
    part = trimesh.boolean.union([_box((170.0, 150.0, plate_mm), (0.0, 0.0, plate_mm / 2)), section],
                                 engine="manifold")
    # the joint line: the section's outline at the plate's top, about 2 mm a sample, straight
    # sides joined by quarter circles
    hx, hy, r = x_mm / 2 - radius_mm, y_mm / 2 - radius_mm, radius_mm
    loop = []
    for k, (cx, cy) in enumerate([(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]):
        start = k * np.pi / 2
        arc = start + np.linspace(0.0, np.pi / 2, 7)[:, None]
        loop.append(np.hstack([cx + r * np.cos(arc), cy + r * np.sin(arc)]))
        nxt = [(-hx, hy), (-hx, -hy), (hx, -hy), (hx, hy)][k]
        end, to = loop[-1][-1], np.array(nxt) + r * np.array([np.cos(start + np.pi / 2), np.sin(start + np.pi / 2)])
        steps = max(int(np.ceil(np.linalg.norm(to - end) / 2.0)), 1)
        loop.append(end + (to - end) * (np.arange(1, steps) / steps)[:, None])
    xy = np.vstack(loop + [loop[0][:1]])
    seam = np.column_stack([xy, np.full(len(xy), plate_mm)])
    return part, [seam]


def box_corner(plate_mm: float = 8.0, wall_mm: float = 8.0, height_mm: float = 80.0, length_mm: float = 150.0
               ) -> tuple[trimesh.Trimesh, list[np.ndarray]]:
    corner = -60.0  # the walls' inner faces: y = corner (wall a, along x) and x = corner (wall b, along y)
    far = corner + length_mm
    wall_a = _box((length_mm + wall_mm, wall_mm, height_mm),
                  ((corner - wall_mm + far) / 2, corner - wall_mm / 2, plate_mm + height_mm / 2 - 0.01))
    wall_b = _box((wall_mm, length_mm + wall_mm, height_mm),
                  (corner - wall_mm / 2, (corner - wall_mm + far) / 2, plate_mm + height_mm / 2 - 0.01))
    part = trimesh.boolean.union([_box((190.0, 190.0, plate_mm), (15.0, 15.0, plate_mm / 2)), wall_a, wall_b],
                                 engine="manifold")
    along = np.arange(0.0, length_mm - 1.9, 2.0)
    up = np.arange(0.0, height_mm - 1.9, 2.0)
    seams = [np.column_stack([corner + along, np.full_like(along, corner), np.full_like(along, plate_mm)]),
             np.column_stack([np.full_like(along, corner), corner + along, np.full_like(along, plate_mm)]),
             np.column_stack([np.full_like(up, corner), np.full_like(up, corner), plate_mm + up])]
    return part, seams


def crossed_webs(plate_mm: float = 8.0, web_mm: float = 8.0, height_mm: float = 50.0, arm_mm: float = 80.0
                 ) -> tuple[trimesh.Trimesh, list[np.ndarray]]:
    half = web_mm / 2
    webs = [_box((2 * arm_mm, web_mm, height_mm), (0.0, 0.0, plate_mm + height_mm / 2 - 0.01)),
            _box((web_mm, 2 * arm_mm, height_mm), (0.0, 0.0, plate_mm + height_mm / 2 - 0.01))]
    part = trimesh.boolean.union([_box((2 * arm_mm + 20.0, 2 * arm_mm + 20.0, plate_mm), (0.0, 0.0, plate_mm / 2)),
                                  *webs], engine="manifold")
    # one fillet in each quadrant's inside corner, round it: along one web's face to the corner,
    # then along the other's
    along = np.arange(arm_mm - 2.0, half - 0.01, -2.0)
    seams = []
    for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        first = np.column_stack([sx * along, np.full_like(along, sy * half)])
        second = np.column_stack([np.full_like(along, sx * half), sy * along])[::-1][1:]
        xy = np.vstack([first, second])
        seams.append(np.column_stack([xy, np.full(len(xy), plate_mm)]))
    return part, seams


def ribbed_panel(plate_mm: float = 6.0, rib_mm: float = 6.0, height_mm: float = 40.0, pitch_mm: float = 50.0,
                 length_mm: float = 160.0) -> tuple[trimesh.Trimesh, list[np.ndarray]]:
    ribs = [_box((length_mm, rib_mm, height_mm), (0.0, y, plate_mm + height_mm / 2 - 0.01))
            for y in (-pitch_mm, 0.0, pitch_mm)]
    part = trimesh.boolean.union([_box((length_mm + 20.0, 2 * pitch_mm + 50.0, plate_mm), (0.0, 0.0, plate_mm / 2)),
                                  *ribs], engine="manifold")
    x = np.arange(-length_mm / 2 + 2.0, length_mm / 2 - 1.9, 2.0)
    seams = [np.column_stack([x, np.full_like(x, y + side * rib_mm / 2), np.full_like(x, plate_mm)])
             for y in (-pitch_mm, 0.0, pitch_mm) for side in (-1, 1)]
    return part, seams


def _half_space(normal: np.ndarray, offset_mm: float) -> trimesh.Trimesh:
    """A cube 1 m across holding the points p with normal . p <= offset_mm near the origin."""
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    cube = trimesh.creation.box((1000.0, 1000.0, 1000.0))
    cube.apply_translation([0.0, 0.0, -500.0])  # its top face the plane z = 0
    cube.apply_transform(trimesh.geometry.align_vectors([0.0, 0.0, 1.0], normal))
    cube.apply_translation(offset_mm * normal)
    return cube


def mitred_elbow(plate_mm: float = 8.0, outer_mm: float = 30.0, wall_mm: float = 5.0, bend_mm: float = 80.0,
                 reach_mm: float = 110.0) -> tuple[trimesh.Trimesh, list[np.ndarray]]:
    """A pipe standing on a plate, filleted round its foot, turned through 90 deg by a mitre: the
    vertical leg cut by the plane x + z = bend_mm + plate_mm and a leg along +x butt-welded to it."""
    H = bend_mm + plate_mm  # the legs' axes meet at (0, 0, H)
    vertical = trimesh.creation.annulus(r_min=outer_mm - wall_mm, r_max=outer_mm, height=2 * H, sections=128)
    vertical.apply_translation([0.0, 0.0, H - 5.0])  # its foot sunk 5 mm into the plate
    vertical = trimesh.boolean.intersection([vertical, _half_space([1.0, 0.0, 1.0], H / np.sqrt(2))],
                                            engine="manifold")
    across = trimesh.creation.annulus(r_min=outer_mm - wall_mm, r_max=outer_mm, height=reach_mm + 2 * outer_mm,
                                      sections=128)
    across.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0.0, 1.0, 0.0]))
    across.apply_translation([(reach_mm - 2 * outer_mm) / 2, 0.0, H])
    across = trimesh.boolean.intersection([across, _half_space([-1.0, 0.0, -1.0], -H / np.sqrt(2))],
                                          engine="manifold")
    part = _above_table(trimesh.boolean.union([_box((170.0, 150.0, plate_mm), (20.0, 0.0, plate_mm / 2)), vertical,
                                               across], engine="manifold"))
    phi = np.linspace(0.0, 2 * np.pi, 181)[:, None]
    foot = np.hstack([outer_mm * np.cos(phi), outer_mm * np.sin(phi), np.full_like(phi, plate_mm)])
    # the mitre: the outer wall where x + z = H, an ellipse from the bend's outside (convex, at
    # x = -outer_mm) to its inside (concave, under the leg along x)
    mitre = np.hstack([outer_mm * np.cos(phi), outer_mm * np.sin(phi), H - outer_mm * np.cos(phi)])
    foot[-1], mitre[-1] = foot[0], mitre[0]
    return part, [foot, mitre]


def s_web(plate_mm: float = 8.0, web_mm: float = 8.0, height_mm: float = 45.0, amplitude_mm: float = 20.0,
          length_mm: float = 160.0) -> tuple[trimesh.Trimesh, list[np.ndarray]]:
    """A web bent to an S in plan (one period of a sine) standing on a plate, filleted both sides."""
    x = np.linspace(-length_mm / 2, length_mm / 2, 97)
    k = 2 * np.pi / length_mm
    y = amplitude_mm * np.sin(k * x)
    normal = np.column_stack([-amplitude_mm * k * np.cos(k * x), np.ones_like(x)])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    mid = np.column_stack([x, y])
    # the web as hulls of consecutive cross-sections (each convex), set 0.01 mm into the plate
    sections = [np.array([[*(mid[i] + side * web_mm / 2 * normal[i]), z]
                          for side in (-1, 1) for z in (plate_mm - 0.01, plate_mm + height_mm)]) for i in range(len(x))]
    pieces = [trimesh.convex.convex_hull(np.vstack([a, b])) for a, b in zip(sections[:-1], sections[1:])]
    plate = _box((length_mm + 30.0, 2 * amplitude_mm + 110.0, plate_mm), (0.0, 0.0, plate_mm / 2))
    part = trimesh.boolean.union([plate, *pieces], engine="manifold")
    inside = (np.abs(x) <= length_mm / 2 - 2.0)
    seams = [np.column_stack([mid[inside] + side * web_mm / 2 * normal[inside], np.full(inside.sum(), plate_mm)])
             for side in (1, -1)]
    seams[1] = seams[1][::-1]
    return part, seams


def lateral(header_mm: float = 40.0, header_wall_mm: float = 5.0, branch_mm: float = 24.0, branch_wall_mm: float = 4.0,
            angle_deg: float = 45.0, header_length_mm: float = 220.0, branch_length_mm: float = 110.0
            ) -> tuple[trimesh.Trimesh, list[np.ndarray]]:
    """A branch pipe set on a header pipe lying on the table, leaning angle_deg from the vertical
    along the header, its axis meeting the header's: filleted round its foot."""
    lean = np.radians(angle_deg)
    header = trimesh.creation.annulus(r_min=header_mm - header_wall_mm, r_max=header_mm, height=header_length_mm,
                                      sections=128)
    header.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0.0, 1.0, 0.0]))
    header.apply_translation([0.0, 0.0, header_mm])
    # the branch from the header's axis out, less the header's solid: set on its outer wall
    branch = trimesh.creation.annulus(r_min=branch_mm - branch_wall_mm, r_max=branch_mm, height=2 * branch_length_mm,
                                      sections=128)
    branch.apply_transform(trimesh.transformations.rotation_matrix(lean, [0.0, 1.0, 0.0]))
    branch.apply_translation([0.0, 0.0, header_mm])
    solid = trimesh.creation.cylinder(radius=header_mm - 0.01, height=header_length_mm + 10.0, sections=128)
    solid.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0.0, 1.0, 0.0]))
    solid.apply_translation([0.0, 0.0, header_mm])
    branch = trimesh.boolean.difference([branch, solid], engine="manifold")
    part = _above_table(trimesh.boolean.union([header, branch], engine="manifold"))
    # the joint line: the branch's outer wall where it meets the header's, p = c + t d + r (cos phi e1
    # + sin phi e2), t from (t cos(lean) - r cos(phi) sin(lean))^2 + r^2 sin(phi)^2 = R^2
    d, e1, e2 = (np.array([np.sin(lean), 0.0, np.cos(lean)]), np.array([np.cos(lean), 0.0, -np.sin(lean)]),
                 np.array([0.0, 1.0, 0.0]))
    phi = np.linspace(0.0, 2 * np.pi, 181)[:, None]
    t = (branch_mm * np.cos(phi) * np.sin(lean) + np.sqrt(header_mm**2 - (branch_mm * np.sin(phi))**2)) / np.cos(lean)
    seam = np.array([0.0, 0.0, header_mm]) + t * d + branch_mm * (np.cos(phi) * e1 + np.sin(phi) * e2)
    seam[-1] = seam[0]
    return part, [seam]


PARTS = {"tilted_pipe": tilted_pipe, "gusset": gusset, "reducer_column": reducer_column, "square_column": square_column,
         "box_corner": box_corner, "crossed_webs": crossed_webs, "ribbed_panel": ribbed_panel,
         "mitred_elbow": mitred_elbow, "s_web": s_web, "lateral": lateral}


def write_part(name: str, out: Path) -> Path:
    part, seams = PARTS[name]()
    if not part.is_watertight:
        raise RuntimeError(f"{name}: the mesh is not watertight")
    folder = out / name
    folder.mkdir(parents=True, exist_ok=True)
    part.export(folder / "part.stl")
    rows = [f"{k},{p[0]:.3f},{p[1]:.3f},{p[2]:.3f}" for k, seam in enumerate(seams) for p in seam]
    (folder / "seam.csv").write_text("seam_id,x,y,z\n" + "\n".join(rows) + "\n")
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path, help="a folder for one sub-folder per part")
    parser.add_argument("--parts", nargs="+", choices=sorted(PARTS), default=sorted(PARTS))
    args = parser.parse_args()
    for name in args.parts:
        print(f"wrote {write_part(name, args.out)}")


if __name__ == "__main__":
    main()
