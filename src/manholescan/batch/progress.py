"""Progress of a batch run on stderr: a tqdm bar (rate, ETA) on a terminal, plain lines otherwise."""

from __future__ import annotations

import sys
import time
from typing import Any

LOG_EVERY_S = 10.0  #: plain progress lines: at least this often ...
LOG_EVERY_FRACTION = 0.10  #: ... or at every tenth of the scans


class Progress:
    """A tqdm bar on a terminal, plain lines every ~10 % or 10 s otherwise, or nothing (``enabled=False``)."""

    def __init__(self, total: int, enabled: bool, stream: Any = None, *, earlier: int = 0) -> None:
        self.total, self.done, self.abnormal, self.errors = total, 0, 0, 0
        self.stream = sys.stderr if stream is None else stream
        self.start = self.last_time = time.monotonic()
        self.next_fraction = LOG_EVERY_FRACTION
        self.bar = None
        self.lines = False
        if not enabled:
            return
        isatty = getattr(self.stream, "isatty", None)
        if callable(isatty) and isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, file=self.stream, unit="scan", dynamic_ncols=True,
                            desc="manholescan batch", smoothing=0.1)
            if earlier:
                self.bar.write(f"manholescan batch: {earlier} scan(s) done earlier, {total} to go", file=self.stream)
        else:
            self.lines = True
            self._line(f"{total} scan(s) to inspect" + (f" ({earlier} done earlier)" if earlier else ""))

    def _line(self, text: str) -> None:
        print(f"manholescan batch: {text}", file=self.stream, flush=True)

    def update(self, row: dict[str, str]) -> None:
        self.done += 1
        self.abnormal += row["status"] == "abnormal"
        self.errors += bool(row["error"])
        if self.bar is not None:
            self.bar.set_postfix(abnormal=self.abnormal, errors=self.errors, refresh=False)
            self.bar.update(1)
        elif self.lines:
            now = time.monotonic()
            fraction = self.done / self.total
            if fraction >= self.next_fraction or now - self.last_time >= LOG_EVERY_S or self.done == self.total:
                while self.next_fraction <= fraction:
                    self.next_fraction += LOG_EVERY_FRACTION
                self.last_time = now
                elapsed = now - self.start
                eta = elapsed / self.done * (self.total - self.done)
                self._line(f"{self.done}/{self.total} ({fraction:.0%}), {self.abnormal} abnormal, "
                           f"{self.errors} error(s), {elapsed:.1f} s elapsed, "
                           f"{self.done / elapsed if elapsed > 0 else 0.0:.2f} scan/s, ETA {eta:.0f} s")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
