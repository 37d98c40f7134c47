"""``run.json`` as an observer: written whole at the end of the run (:mod:`cosim.provenance`
gives its content), also after a failure or an interruption."""
from __future__ import annotations

import json
import logging
import os
from pathlib import Path

from ..output.result_files import note_written, write_whole, written
from .base import Observer, RunEvent
from .recorder import RecordingError

__all__ = ["RunRecordObserver", "write_run_json"]

log = logging.getLogger("cosim")


def write_run_json(folder: Path, info: dict) -> None:
    """``folder/run.json`` written whole or not at all, never through a link (temporary name, then
    ``os.replace``: :func:`cosim.output.result_files.replacing`), with ``files``: the manifest of what
    this run wrote into the folder, run.json included; RecordingError naming the file when it
    cannot be (a full disk)."""
    path = Path(folder) / "run.json"
    note_written(path)
    info = dict(info, files=written(folder))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_whole(path, json.dumps(info, indent=2, default=str))
    except OSError as e:
        raise RecordingError(f"cannot write {path}: {e.strerror or e}") from None


class RunRecordObserver(Observer):
    """Writes ``run.json`` into ``output_dir`` at ``finished`` (:func:`cosim.provenance.run_record`
    of the event's record); put it last, so that it records what the other observers did (rows, their failures)."""

    every_step = False

    def __init__(self, output_dir: str | os.PathLike):
        self.output_dir = Path(output_dir)

    def notify(self, event: RunEvent) -> None:
        if event.kind == "finished":
            from ..provenance import run_record
            write_run_json(self.output_dir, run_record(event.record, event.time))
