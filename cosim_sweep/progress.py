"""The progress bar of a sweep (tqdm, on stderr): runs done of the total, ok and failed, time left."""
from __future__ import annotations

import sys
from typing import Mapping

from .rows import STATUS_OK

__all__ = ["ProgressBar"]


class ProgressBar:
    """Counts the runs as their rows arrive; draws a bar when ``enabled`` (else only counts).
    ``done``: ``{run_id: status}`` of the runs in the table at the start."""

    def __init__(self, total: int, initial: int, enabled: bool, done: Mapping[str, str]):
        self.ok = sum(1 for v in done.values() if v == STATUS_OK)
        self.failed = len(done) - self.ok
        self.bar = None
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=initial, unit="run", desc="sweep", file=sys.stderr,
                            dynamic_ncols=True, smoothing=0.1)
            self.bar.set_postfix(ok=self.ok, failed=self.failed)

    def update(self, status: str) -> None:
        """One more row, of ``status``."""
        if status == STATUS_OK:
            self.ok += 1
        else:
            self.failed += 1
        if self.bar is not None:
            self.bar.set_postfix(ok=self.ok, failed=self.failed, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
