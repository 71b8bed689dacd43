"""URScript for a scan path, and a check that a script only calls URScript functions correctly.

The program sets the scanner as the TCP, moves to each pass's approach pose with ``movej``,
runs the pass with ``movel`` through every pose at the scan speed (blended, so the controller
does not stop at each one) and retracts. Poses are ``p[x, y, z, rx, ry, rz]`` in the robot's
base frame (metres, rotation vector in radians): the frame of the DH table the robot's MJCF
was built from, which is the frame the UR controller calls 'base'.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

# URScript functions a scan program may use, with their (min, max) argument counts
# (from the URScript manual: movej(q, a, v, t, r), movel(pose, a, v, t, r), ...)
KNOWN_FUNCTIONS = {"movej": (1, 5), "movel": (1, 5), "movep": (1, 4), "servoj": (1, 6), "set_tcp": (1, 1),
                   "set_payload": (1, 3), "textmsg": (1, 2), "sleep": (1, 1), "stopl": (1, 2), "stopj": (1, 1),
                   "sync": (0, 0)}


def ur_pose(T: np.ndarray) -> str:
    x, y, z = T[:3, 3]
    rx, ry, rz = Rotation.from_matrix(T[:3, :3]).as_rotvec()
    return f"p[{x:.6f}, {y:.6f}, {z:.6f}, {rx:.6f}, {ry:.6f}, {rz:.6f}]"


def scan_program(passes: list[tuple[np.ndarray, np.ndarray, np.ndarray]], T_base_marker: np.ndarray,
                 T_flange_scanner: np.ndarray, speed_m_s: float, name: str = "weld_scan",
                 approach_speed_m_s: float = 0.1, blend_m: float = 0.0005, payload_kg: float = 0.8) -> str:
    """The program for passes of (approach (4, 4), poses (K, 4, 4), retract (4, 4)) T_marker_scanner."""
    lines = [f"def {name}():",
             "  # scans the localized weld seam: one movel pass per segment of the scan path",
             "  # assumptions: the workpiece (marker frame) lies where the cell model puts it against the",
             "  # robot base, which carried every pose into the base frame;",
             "  # the TCP is the laser scanner's origin (z along the laser, x along the line);",
             "  # the profiler is triggered by the controller's own I/O or fieldbus, not by this program",
             f"  set_tcp({ur_pose(T_flange_scanner)})",
             f"  set_payload({payload_kg:.2f})"]
    for k, (approach, poses, retract) in enumerate(passes):
        lines.append(f'  textmsg("scan pass {k + 1} of {len(passes)}")')
        lines.append(f"  movej({ur_pose(T_base_marker @ approach)}, a=1.0, v=0.5)")
        lines.append(f"  movel({ur_pose(T_base_marker @ poses[0])}, a=0.5, v={approach_speed_m_s:.4f})")
        for T in poses[1:-1]:
            lines.append(f"  movel({ur_pose(T_base_marker @ T)}, a=0.5, v={speed_m_s:.4f}, r={blend_m:.4f})")
        lines.append(f"  movel({ur_pose(T_base_marker @ poses[-1])}, a=0.5, v={speed_m_s:.4f})")
        lines.append(f"  movel({ur_pose(T_base_marker @ retract)}, a=0.5, v={approach_speed_m_s:.4f})")
    lines += ["end", f"{name}()"]
    return "\n".join(lines) + "\n"


def _split_arguments(text: str) -> list[str]:
    """Top-level comma-separated arguments (brackets and parentheses nest)."""
    args, depth, current = [], 0, ""
    for ch in text:
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        if ch == "," and depth == 0:
            args.append(current.strip())
            current = ""
        else:
            current += ch
    if current.strip():
        args.append(current.strip())
    return args


def check_urscript(text: str) -> list[str]:
    """Problems of a script: unknown functions, wrong argument counts, malformed poses, unbalanced
    def/end. An empty list means every statement is a known URScript call with a valid arity."""
    problems, defined, depth = [], set(), 0
    call = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\((.*)\)$")
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith("def "):
            m = re.match(r"^def ([A-Za-z_][A-Za-z0-9_]*)\(\):$", line)
            if not m:
                problems.append(f"line {number}: malformed def: {line}")
            else:
                defined.add(m.group(1))
            depth += 1
            continue
        if line == "end":
            depth -= 1
            if depth < 0:
                problems.append(f"line {number}: 'end' without 'def'")
            continue
        m = call.match(line)
        if not m:
            problems.append(f"line {number}: not a function call: {line}")
            continue
        fn, args = m.group(1), _split_arguments(m.group(2))
        if fn in defined:
            if args:
                problems.append(f"line {number}: {fn}() takes no arguments")
            continue
        if fn not in KNOWN_FUNCTIONS:
            problems.append(f"line {number}: {fn} is not a URScript function this check knows")
            continue
        lo, hi = KNOWN_FUNCTIONS[fn]
        if not lo <= len(args) <= hi:
            problems.append(f"line {number}: {fn} takes {lo}-{hi} arguments, got {len(args)}")
        for arg in args:
            value = arg.split("=", 1)[-1].strip()
            if value.startswith("p["):
                parts = _split_arguments(value[2:-1]) if value.endswith("]") else []
                if len(parts) != 6 or not all(re.fullmatch(r"-?\d+(\.\d+)?(e-?\d+)?", p) for p in parts):
                    problems.append(f"line {number}: a pose must be p[x, y, z, rx, ry, rz] of numbers: {value}")
    if depth != 0:
        problems.append("def and end do not balance")
    return problems


def program_for_scan_path(scan_path: Path, scene: Path) -> tuple[str, int, int]:
    """The checked URScript program that runs scan_path.json on the scene's robot, with its numbers
    of passes and movel poses; a program failing its check raises CellError."""
    from cell.errors import CellError
    from cell.motion.kinematics import ArmKinematics
    from cell.sensors.scanner import ScannerSpec
    from cell.sim.scene import load_cell
    from weldmap.scanplan import read_scan_path_doc

    doc = read_scan_path_doc(scan_path)
    cell = load_cell(scene, scanner=ScannerSpec())
    kin = ArmKinematics.from_cell(cell)
    data = cell.make_data()
    q = data.qpos[cell.qpos_indices].copy()
    T_flange_scanner = np.linalg.inv(kin.forward(q, "flange")) @ kin.forward(q, "scanner")
    T_base_marker = kin.T_base_world @ cell.T_world_workpiece(data)
    passes = [(np.asarray(seg["approach"]), np.asarray(seg["poses"]).reshape(-1, 4, 4), np.asarray(seg["retract"]))
              for seg in doc["segments"]]
    text = scan_program(passes, T_base_marker, T_flange_scanner, float(doc["options"]["speed_m_s"]))
    problems = check_urscript(text)
    if problems:
        raise CellError("the generated URScript fails its check: " + "; ".join(problems[:5]))
    return text, len(passes), sum(len(p[1]) for p in passes)

