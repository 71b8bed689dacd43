"""`cell view` picks the native viewer with a display and the web viewer without, and the web
viewer really serves the recording on localhost."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest
import rerun as rr

from cell.errors import CellError
from cell.viz.viewing import has_display, viewer_launch


@pytest.fixture
def run_with_recording(tmp_path):
    rec = rr.RecordingStream("weld_twin_test")
    rec.save(tmp_path / "episode.rrd")
    rec.log("world/seam", rr.LineStrips3D([np.zeros((2, 3))]), static=True)
    rec.flush()
    rec.disconnect()
    return tmp_path


def test_native_viewer_with_a_display_and_web_viewer_without(run_with_recording):
    native = viewer_launch(run_with_recording, display=True)
    assert native.url is None and native.argv[-1].endswith("episode.rrd") and "--web-viewer" not in native.argv
    web = viewer_launch(run_with_recording, display=False, port=9555)
    assert "--web-viewer" in web.argv and web.url.startswith("http://127.0.0.1:9555") and web.blocks
    assert "no display" in web.message
    assert "as asked" in viewer_launch(run_with_recording, web=True, display=True).message
    assert has_display({"DISPLAY": ":0"}) and has_display({"WAYLAND_DISPLAY": "wayland-0"})
    if sys.platform.startswith("linux"):  # elsewhere a desktop session is assumed
        assert not has_display({})


def test_a_missing_recording_is_named(tmp_path):
    with pytest.raises(CellError, match="episode.rrd does not exist"):
        viewer_launch(tmp_path)


def test_the_web_viewer_serves_on_localhost(run_with_recording):
    launch = viewer_launch(run_with_recording, display=False, port=9556)
    # its own process group: the rerun script starts the viewer binary as a child, which must go too
    server = subprocess.Popen(launch.argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        for _ in range(60):
            try:
                with urllib.request.urlopen("http://127.0.0.1:9556/", timeout=1) as response:
                    assert response.status == 200
                    break
            except OSError:
                time.sleep(0.25)
        else:
            pytest.fail("the web viewer did not answer on 127.0.0.1:9556 within 15 s")
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=10)
