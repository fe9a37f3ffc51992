"""The batch journal: one SQLite file (WAL mode) with a row per finished scan, committed as it finishes.

Tables::

    meta(name, value)      the settings of the run (method, parameters, units, intrinsics)
    items(idx, key, ...)   this run's scans in input order, rebuilt at each start (the plan)
    rows(key, topic, timestamp_ns, <RESULT_COLUMNS>)   one row per finished scan, kept across runs

Each row is its own transaction, and with ``synchronous=FULL`` a commit is on disk when ``record``
returns: a run killed at any moment (SIGKILL, power loss) keeps every row recorded and none half
written, so ``--resume`` only has to skip the keys it finds. The key of a row is (resolved file,
topic, timestamp_ns), unique in ``rows``: a scan is never there twice. Nothing is held in memory but
SQLite's page cache (about 2 MB), whatever the number of scans: the plan, the duplicate check, the
report names, the resume check and the final ordered ``results.csv`` all go through the file.
"""

from __future__ import annotations

import json
import os
import sqlite3
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from .inputs import Scan

RESULT_COLUMNS: tuple[str, ...] = (
    "file", "status", "anomaly_type", "height_cm", "error", "method", "seconds", "report",
    "bag", "topic", "timestamp_ns",
)
PLAN_CHUNK = 1000  #: scans inserted per transaction while planning
PENDING_CHUNK = 256  #: pending scans fetched at a time

_ROW_COLUMNS = ", ".join(c for c in RESULT_COLUMNS if c not in ("topic", "timestamp_ns"))
_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS rows (
    key TEXT NOT NULL, topic TEXT NOT NULL, timestamp_ns TEXT NOT NULL,
    {", ".join(f"{c} TEXT NOT NULL" for c in RESULT_COLUMNS if c not in ("topic", "timestamp_ns"))},
    PRIMARY KEY (key, topic, timestamp_ns));
CREATE TABLE IF NOT EXISTS items (
    idx INTEGER PRIMARY KEY, key TEXT NOT NULL, topic TEXT NOT NULL, timestamp_ns TEXT NOT NULL,
    file TEXT NOT NULL, info_topic TEXT NOT NULL, info_timestamp_ns TEXT NOT NULL,
    stem TEXT NOT NULL, digest TEXT NOT NULL, UNIQUE (key, topic, timestamp_ns));
"""


@dataclass(frozen=True)
class Planned:
    """A scan of the plan, with its place in the input order and its report name."""

    index: int
    scan: Scan
    stem: str


@dataclass(frozen=True)
class Counts:
    """Rows of the current plan: how many finished, abnormal, failed, and how many scans it has."""

    total: int
    finished: int
    abnormal: int
    errors: int


class Journal:
    """The journal of one output folder; use as a context manager (``with Journal(...) as j``)."""

    def __init__(self, path: Path, *, resume: bool, settings: dict[str, object]) -> None:
        """Open (``resume``) or start afresh the journal at ``path``; on resume the settings must match."""
        self.path = path
        self.replaced_rows = 0
        if not resume:
            self.replaced_rows = row_count(path)
            for suffix in ("", "-wal", "-shm"):
                Path(f"{path}{suffix}").unlink(missing_ok=True)
        try:
            self.db = sqlite3.connect(path, isolation_level=None)  # transactions are explicit
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=FULL")
            self.db.executescript(_SCHEMA)
        except sqlite3.DatabaseError as exc:
            raise InputError(f"not a batch journal or cannot be opened: {exc}", path=path) from None
        self.db.create_function("fold", 1, str.lower, deterministic=True)
        self._check_settings(settings, resume)

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.db.close()

    def _check_settings(self, settings: dict[str, object], resume: bool) -> None:
        """Store the run's settings, or on resume refuse a journal made with other ones."""
        text = json.dumps(settings, sort_keys=True)
        found = self.db.execute("SELECT value FROM meta WHERE name = 'settings'").fetchone()
        if resume and found is not None and found[0] != text:
            before = json.loads(found[0])
            changed = sorted(k for k in set(before) | set(settings) if before.get(k) != settings.get(k))
            raise InputError(f"the journal was made with other settings ({', '.join(changed)}): rerun without "
                             "--resume to start afresh, or choose another --out", path=self.path)
        self.db.execute("INSERT OR REPLACE INTO meta VALUES ('settings', ?)", (text,))

    # ------------------------------------------------------------------------------------ the plan

    def plan(self, scans: Iterable[Scan]) -> int:
        """Replace the plan with ``scans`` (in order; duplicates kept at their first place); its size.

        Report names are the stems, with ``-<digest>`` added to every stem that collides with another
        (case-insensitively), as ``unique_stems`` names them.
        """
        self.db.execute("BEGIN")
        try:
            self.db.execute("DELETE FROM items")
            batch: list[tuple[str, ...]] = []
            for scan in scans:
                batch.append((scan.key, scan.topic, scan.timestamp_ns, scan.file, scan.info_topic,
                              scan.info_timestamp_ns, scan.stem(), scan.digest()))
                if len(batch) >= PLAN_CHUNK:
                    self._insert(batch)
            self._insert(batch)
            self.db.execute(
                "UPDATE items SET stem = stem || '-' || digest WHERE fold(stem) IN "
                "(SELECT fold(stem) FROM items GROUP BY fold(stem) HAVING count(*) > 1)")
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        return self.db.execute("SELECT count(*) FROM items").fetchone()[0]

    def _insert(self, batch: list[tuple[str, ...]]) -> None:
        self.db.executemany(
            "INSERT OR IGNORE INTO items (key, topic, timestamp_ns, file, info_topic, info_timestamp_ns, stem,"
            " digest) VALUES (?, ?, ?, ?, ?, ?, ?, ?)", batch)
        batch.clear()

    def _pending_where(self, retry_errors: bool) -> str:
        return "rows.key IS NULL" + (" OR rows.error != ''" if retry_errors else "")

    def count_pending(self, retry_errors: bool = False) -> int:
        """Scans of the plan without a row (or with an error row, with ``retry_errors``)."""
        return self.db.execute(
            f"SELECT count(*) FROM items LEFT JOIN rows USING (key, topic, timestamp_ns) "
            f"WHERE {self._pending_where(retry_errors)}").fetchone()[0]

    def pending(self, retry_errors: bool = False) -> Iterator[Planned]:
        """The scans still to do, in input order, fetched a chunk at a time (rows may be recorded meanwhile)."""
        last = -1
        while True:
            chunk = self.db.execute(
                "SELECT idx, items.key, items.topic, items.timestamp_ns, items.file, info_topic, info_timestamp_ns,"
                f" stem FROM items LEFT JOIN rows USING (key, topic, timestamp_ns) WHERE idx > ? AND "
                f"({self._pending_where(retry_errors)}) ORDER BY idx LIMIT ?", (last, PENDING_CHUNK)).fetchall()
            if not chunk:
                return
            for idx, key, topic, stamp, file, info_topic, info_stamp, stem in chunk:
                yield Planned(idx, Scan(file, key, topic, stamp, info_topic, info_stamp), stem)
            last = chunk[-1][0]

    # ------------------------------------------------------------------------------------ the rows

    def record(self, scan: Scan, row: dict[str, str]) -> None:
        """Store the row of a finished scan (replacing an earlier one of the same key); on disk on return."""
        values = [row.get(c, "") for c in RESULT_COLUMNS if c not in ("topic", "timestamp_ns")]
        self.db.execute(
            f"INSERT OR REPLACE INTO rows (key, topic, timestamp_ns, {_ROW_COLUMNS}) "
            f"VALUES (?, ?, ?, {', '.join('?' * len(values))})", [scan.key, scan.topic, scan.timestamp_ns, *values])

    def ordered_rows(self) -> Iterator[dict[str, str]]:
        """The rows of the plan's scans in input order (streamed; scans without a row are left out)."""
        columns = ", ".join(f"rows.{c}" for c in RESULT_COLUMNS)
        cursor = self.db.execute(
            f"SELECT {columns} FROM items JOIN rows USING (key, topic, timestamp_ns) ORDER BY idx")
        for values in cursor:
            yield dict(zip(RESULT_COLUMNS, values))

    def counts(self) -> Counts:
        """Counts over the plan's scans."""
        total, finished, abnormal, errors = self.db.execute(
            "SELECT count(*), count(rows.key), coalesce(sum(rows.status = 'abnormal'), 0), "
            "coalesce(sum(rows.error != ''), 0) FROM items LEFT JOIN rows USING (key, topic, timestamp_ns)").fetchone()
        return Counts(total, finished, abnormal, errors)


def row_count(path: str | Path) -> int:
    """Rows in a journal, which another process may be writing (0 if there is none or it cannot be read)."""
    if not Path(path).exists():
        return 0
    try:
        db = sqlite3.connect(f"file:{os.fspath(path)}?mode=ro", uri=True, timeout=1.0)
        try:
            return db.execute("SELECT count(*) FROM rows").fetchone()[0]
        finally:
            db.close()
    except sqlite3.Error:
        return 0


def journal_rows(path: str | Path) -> list[dict[str, str]]:
    """Every row of a journal, in no particular order (for inspection and tests; opened read-only)."""
    uri = f"file:{os.fspath(path)}?mode=ro"
    db = sqlite3.connect(uri, uri=True)
    try:
        columns = ", ".join(RESULT_COLUMNS)
        return [dict(zip(RESULT_COLUMNS, values)) for values in db.execute(f"SELECT {columns} FROM rows")]
    finally:
        db.close()
