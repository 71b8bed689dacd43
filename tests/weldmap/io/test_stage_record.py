"""Stage keys: they change with the options and with the bytes of the inputs, not with how a stage
is run; a record is written whole or not at all."""

from __future__ import annotations

import json
from dataclasses import dataclass

from weldmap.io.stage_record import KEY_FIELD, is_done, stage_key, write_record


@dataclass(frozen=True)
class Options:
    threshold: float = 0.5
    overwrite: bool = False


def test_the_key_follows_options_and_input_bytes_but_not_overwrite(tmp_path):
    image = tmp_path / "a.png"
    image.write_bytes(b"one")
    key = stage_key(Options(), [image])
    assert stage_key(Options(overwrite=True), [image]) == key
    assert stage_key(Options(threshold=0.6), [image]) != key
    image.write_bytes(b"two")
    assert stage_key(Options(), [image]) != key
    renamed = tmp_path / "b.png"
    image.rename(renamed)
    image.write_bytes(b"one")
    assert stage_key(Options(), [image]) == key and stage_key(Options(), [renamed]) != key


def test_a_record_is_done_only_with_its_key(tmp_path):
    record = tmp_path / "stage.json"
    assert not is_done(record, "k")
    write_record(record, {"n": 1}, "k")
    assert is_done(record, "k") and not is_done(record, "other")
    assert json.loads(record.read_text()) == {"n": 1, KEY_FIELD: "k"}
    assert [p.name for p in tmp_path.iterdir()] == ["stage.json"]  # no temporary file left
    record.write_text('{"n": 1, "made_fr')  # half a file, as a full disk leaves it
    assert not is_done(record, "k")
    record.write_text("[1, 2]")  # another kind of file
    assert not is_done(record, "k")
