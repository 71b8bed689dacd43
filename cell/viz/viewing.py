"""Opening a recording: rerun's native viewer where there is a display, else its web viewer
served on localhost (rerun's own ``--web-viewer`` mode, which also serves the data over gRPC)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from cell.errors import CellError

GRPC_PORT = 9876  # rerun's default gRPC port, through which the web viewer receives the data


@dataclass(frozen=True)
class ViewerLaunch:
    argv: tuple[str, ...]
    url: str | None
    """The web viewer's address; None for the native viewer."""
    message: str
    blocks: bool
    """The web server runs in the foreground until interrupted."""


def recording_path(target: Path) -> Path:
    target = Path(target)
    rrd = target if target.suffix == ".rrd" else target / "episode.rrd"
    if not rrd.is_file():
        raise CellError(f"{rrd} does not exist: give a run folder of `cell episode` (with episode.rrd) or an .rrd file")
    return rrd


def _rerun_executable() -> str:
    beside = Path(sys.executable).parent / "rerun"  # the one installed with this environment's SDK
    found = str(beside) if beside.is_file() else shutil.which("rerun")
    if found is None:
        raise CellError("the rerun executable was not found: install the project (`pip install -e .`), "
                        "which brings rerun-sdk")
    return found


def has_display(environ: dict[str, str] | None = None) -> bool:
    environ = os.environ if environ is None else environ
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY")) or sys.platform in ("darwin", "win32")


def viewer_launch(target: Path, web: bool = False, port: int = 9090, display: bool | None = None) -> ViewerLaunch:
    rrd = recording_path(target)
    exe = _rerun_executable()
    if not web and (has_display() if display is None else display):
        return ViewerLaunch((exe, str(rrd)), None, f"opening {rrd} in the rerun viewer", blocks=False)
    url = f"http://127.0.0.1:{port}?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{GRPC_PORT}%2Fproxy"
    why = "as asked" if web else "no display here"
    return ViewerLaunch((exe, "--web-viewer", "--web-viewer-port", str(port), "--bind", "127.0.0.1", str(rrd)), url,
                        f"serving {rrd} in rerun's web viewer ({why}): open {url} (Ctrl-C stops it)", blocks=True)


def open_recording(target: Path, web: bool = False, port: int = 9090) -> str:
    """Launch the viewer; returns what was done. The web viewer runs until interrupted."""
    launch = viewer_launch(target, web=web, port=port)
    print(launch.message, flush=True)
    if launch.blocks:
        try:
            subprocess.run(launch.argv, check=False)
        except KeyboardInterrupt:
            pass
        return "web viewer stopped"
    subprocess.Popen(launch.argv, start_new_session=True)
    return "viewer started"
