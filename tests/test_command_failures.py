"""Failures every command shares: Ctrl-C prints one line saying that the same command goes on and
exits 130; an output path the system refuses is named with what to do, exit 2; never a traceback."""

from __future__ import annotations

import pytest


def _interrupted(*args, **kwargs):
    raise KeyboardInterrupt


@pytest.mark.parametrize("prog, module, name, argv", [
    ("weldmap", "weldmap.reconstruction", "reconstruct", ["reconstruct", "CAPTURE", "--out", "RUN"]),
    ("cell", "cell.capture.session", "capture", ["capture", "--preset", "ci", "--out", "RUN"]),
])
def test_ctrl_c_prints_one_line_and_exits_130(prog, module, name, argv, monkeypatch, capsys, tmp_path):
    import importlib

    monkeypatch.setattr(importlib.import_module(module), name, _interrupted)
    main = importlib.import_module(f"{prog}.cli").main
    argv = [str(tmp_path / a) if a.isupper() else a for a in argv]
    assert main(argv) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "interrupted" in err and "same command" in err


@pytest.mark.parametrize("argv", [["cell", "markers", "--out", "FILE"],
                                  ["weldmap", "plan-scan", "FILE"]])
def test_an_output_path_that_is_a_file_is_named(argv, capsys, tmp_path):
    import importlib

    (tmp_path / "FILE").write_text("the user's file\n")
    main = importlib.import_module(f"{argv[0]}.cli").main
    assert main([str(tmp_path / a) if a.isupper() else a for a in argv[1:]]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path / "FILE") in err and "Traceback" not in err
    assert (tmp_path / "FILE").read_text() == "the user's file\n"
