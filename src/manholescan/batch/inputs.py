"""What a batch inspects: folders, glob patterns, manifests, plain files and ROS bags, streamed.

``iter_inputs`` turns the inputs into scan files and bags one at a time (a folder is walked in sorted
order without listing it whole); ``iter_scans`` expands each bag into its frames. ``expand_inputs`` is
the same as a list, with duplicates dropped. Nothing here imports NumPy until it is needed.
"""

from __future__ import annotations

import csv
import glob
import hashlib
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError

LIST_SUFFIXES = (".txt", ".lst")  #: list files; a .txt may also be an XYZ cloud (see is_list_file)
TEXT_CLOUD_SUFFIXES = (".txt", ".csv", ".xyz")
MANIFEST_COLUMN = "file"  #: the column of a CSV manifest that names the scans
_GLOB_CHARS = frozenset("*?[")


@dataclass(frozen=True)
class Scan:
    """One row of a batch: a scan file, or one frame of a bag (topic and timestamp set)."""

    file: str  #: the path as given (the bag for a frame)
    key: str  #: the resolved path: with topic and timestamp_ns, the row's identity for --resume
    topic: str = ""
    timestamp_ns: str = ""  #: digits, '' for a plain file
    info_topic: str = ""  #: the camera info of a depth-image frame
    info_timestamp_ns: str = ""

    @property
    def is_frame(self) -> bool:
        return bool(self.topic)

    def stem(self) -> str:
        """The report name before collisions are resolved: the file's stem, plus topic and time for a frame."""
        stem = Path(self.file).stem if not Path(self.file).is_dir() else Path(self.file).name
        stem = stem or "scan"
        if self.is_frame:
            topic = "_".join(part for part in self.topic.split("/") if part)
            stem = f"{stem}_{topic}_{self.timestamp_ns}"
        return stem

    def digest(self) -> str:
        """8 hex digits of the key, appended to stems that collide (as ``unique_stems`` does)."""
        text = self.key if not self.is_frame else f"{self.key}\0{self.topic}\0{self.timestamp_ns}"
        return hashlib.sha1(text.encode("utf-8")).hexdigest()[:8]


# --------------------------------------------------------------------------------------- files


def _supported_suffixes() -> tuple[str, ...]:
    from ..io.readers import SUPPORTED_SUFFIXES  # pulls numpy in: only when expanding
    from ..io.rosbag import BAG_SUFFIXES

    return SUPPORTED_SUFFIXES + BAG_SUFFIXES


def _is_bag(path: Path) -> bool:
    from ..io.rosbag import is_bag

    return is_bag(path)


def _is_numbers(line: str) -> bool:
    """True if a line is a row of numbers (comma- or whitespace-separated)."""
    tokens = line.replace(",", " ").split()
    if not tokens:
        return False
    try:
        [float(t) for t in tokens]
    except ValueError:
        return False
    return True


def _data_lines(path: Path, limit: int = 2, max_read: int = 200) -> list[str]:
    """The first ``limit`` non-blank, non-``#`` lines of a text file (fewer if it is shorter)."""
    lines: list[str] = []
    try:
        with open(path, encoding="utf-8-sig", errors="replace") as stream:
            for number, line in enumerate(stream):
                text = line.strip()
                if text and not text.startswith("#"):
                    lines.append(text)
                    if len(lines) >= limit:
                        break
                if number >= max_read:
                    break
    except OSError:
        return []
    return lines


def _entry_path(text: str, base: Path) -> Path:
    """A list-file entry as a path: ``~`` expanded, relative entries resolved against ``base``."""
    path = Path(text).expanduser()
    return path if path.is_absolute() else base / path


def is_list_file(path: Path) -> bool:
    """True for a ``.lst`` file, and for a ``.txt`` file that lists paths rather than holding x y z rows.

    A ``.txt`` is a list when its first data line names an existing path, or when it is not a row of
    numbers and neither is the next one (an XYZ file may have one header line such as ``x y z``).
    """
    suffix = path.suffix.lower()
    if suffix not in LIST_SUFFIXES or not path.is_file():
        return False
    if suffix == ".lst":
        return True
    lines = _data_lines(path)
    if not lines:
        return False  # empty or comments only: let the reader say what is wrong with it
    first = lines[0]
    if _entry_path(first, path.parent).exists():
        return True
    if _is_numbers(first):
        return False
    return not (len(lines) > 1 and _is_numbers(lines[1]))


def is_manifest_csv(path: Path) -> bool:
    """True for a ``.csv`` whose header has a ``file`` column (a ``truth.csv`` of ``simulate`` is one)."""
    if path.suffix.lower() != ".csv" or not path.is_file():
        return False
    lines = _data_lines(path, limit=1)
    if not lines or _is_numbers(lines[0]):
        return False
    header = next(csv.reader([lines[0]]), [])
    return MANIFEST_COLUMN in (h.strip().lower() for h in header)


def _looks_like_text_cloud(path: Path) -> bool:
    """True if a text file starts with x y z rows (after at most one header line)."""
    lines = _data_lines(path)
    return any(_is_numbers(line) for line in lines[:2])


def _is_candidate(path: Path, suffixes: tuple[str, ...]) -> bool:
    """Whether a file found in a folder or by a pattern is a scan to inspect.

    Hidden files, unsupported suffixes, PNGs other than ``*_depth.png`` and text files that do not
    start with numbers (``truth.csv``, ``results.csv``, list files, notes) are skipped.
    """
    name = path.name
    suffix = path.suffix.lower()
    if name.startswith(".") or suffix not in suffixes or not path.is_file():
        return False
    if suffix == ".png":
        return name.lower().endswith("_depth.png")
    if suffix in TEXT_CLOUD_SUFFIXES:
        return _looks_like_text_cloud(path)
    return True


def _walk(folder: Path, suffixes: tuple[str, ...]) -> Iterator[Path]:
    """Every scan and bag under ``folder`` (recursive, hidden entries skipped), in sorted path order.

    One folder's entries are sorted at a time, so the order is that of sorting the whole tree by path
    components while only one folder's listing is held. A ROS2 bag folder is yielded, not entered.
    """
    try:
        with os.scandir(folder) as entries:
            names = sorted((e.name, e.is_dir(follow_symlinks=False)) for e in entries if not e.name.startswith("."))
    except OSError:
        return
    for name, is_dir in names:
        path = folder / name
        if is_dir:
            if _is_bag(path):
                yield path
            else:
                yield from _walk(path, suffixes)
        elif _is_candidate(path, suffixes):
            yield path


def _has_glob(text: str) -> bool:
    return any(c in _GLOB_CHARS for c in text)


def _glob(pattern: str, base: Path | None, suffixes: tuple[str, ...]) -> tuple[list[Path], int]:
    """Scans matched by a pattern (folders matched are walked), sorted, and the number of raw matches.

    The matches are sorted, so a pattern's paths are held in memory (about 100 bytes each).
    """
    pattern = os.path.expanduser(pattern)
    if base is not None and not os.path.isabs(pattern):
        matches = [base / m for m in glob.glob(pattern, root_dir=base, recursive=True)]
    else:
        matches = [Path(m) for m in glob.glob(pattern, recursive=True)]
    found: set[Path] = set()
    for match in matches:
        if match.is_dir() and not _is_bag(match):
            found.update(_walk(match, suffixes))
        elif _is_candidate(match, suffixes) or _is_bag(match):
            found.add(match)
    return sorted(found, key=lambda p: p.parts), len(matches)


def _entry(entry: str, base: Path, suffixes: tuple[str, ...], where: str, source: Path) -> Iterator[Path]:
    """The scans of one manifest entry: a pattern, a folder, or a file (kept even if missing)."""
    if _has_glob(entry) and not _entry_path(entry, base).exists():
        matched, _ = _glob(entry, base, suffixes)
        if not matched:
            raise InputError(f"{where}: pattern {entry!r} matches no scans", path=source)
        yield from matched
        return
    target = _entry_path(entry, base)
    if target.is_dir() and not _is_bag(target):
        yield from _walk(target, suffixes)
    else:
        yield target


def _read_list(path: Path, suffixes: tuple[str, ...]) -> Iterator[Path]:
    """The scans a list file names, in its order; a missing entry is kept (it becomes an error row)."""
    try:
        with open(path, encoding="utf-8-sig") as stream:
            for number, line in enumerate(stream, start=1):
                entry = line.strip()
                if entry and not entry.startswith("#"):
                    yield from _entry(entry, path.parent, suffixes, f"line {number}", path)
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read list file: {exc}", path=path) from None


def _read_manifest(path: Path, suffixes: tuple[str, ...]) -> Iterator[Path]:
    """The scans of a CSV manifest's ``file`` column, in its order (blank cells skipped)."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as stream:
            reader = csv.DictReader(line for line in stream if line.strip() and not line.startswith("#"))
            column = next((n for n in reader.fieldnames or () if n.strip().lower() == MANIFEST_COLUMN), None)
            if column is None:
                raise InputError(f"manifest has no {MANIFEST_COLUMN!r} column", path=path)
            for number, row in enumerate(reader, start=2):
                entry = (row.get(column) or "").strip()
                if entry:
                    yield from _entry(entry, path.parent, suffixes, f"row {number}", path)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"cannot read manifest: {exc}", path=path) from None


def _expand_one(text: str, suffixes: tuple[str, ...]) -> Iterator[Path]:
    """The scans of one input, streamed; InputError if it matches nothing."""
    path = Path(text).expanduser()
    count = 0
    if _is_bag(path):
        yield path
        return
    if path.is_dir():
        found = _walk(path, suffixes)
        detail = f"folder holds no supported scans ({', '.join(suffixes)})"
    elif is_list_file(path):
        found, detail = _read_list(path, suffixes), "list file names no scans"
    elif is_manifest_csv(path):
        found, detail = _read_manifest(path, suffixes), "manifest names no scans"
    elif path.exists():  # any other file, whatever its suffix; a FIFO too (it is read as it comes)
        yield path
        return
    elif _has_glob(text):
        matched, raw = _glob(text, None, suffixes)
        found = iter(matched)
        detail = f"pattern {f'matches {raw} file(s) but no supported scans' if raw else 'matches no files'}"
    else:
        raise InputError("no such file or folder", path=text)
    for count, scan in enumerate(found, start=1):
        yield scan
    if not count:
        raise InputError(detail, path=text)


def iter_inputs(inputs: Sequence[str | Path] | str | Path) -> Iterator[Path]:
    """The scan files and bags named by ``inputs``, streamed in order (duplicates not dropped).

    * a folder: every file under it (recursively) with a supported suffix; of the PNGs only
      ``*_depth.png``; text files (.txt/.csv/.xyz) only if they start with x y z rows; ROS bags
      (``.bag``, ``.db3``, ``.mcap``, a folder with ``metadata.yaml``); hidden files and folders skipped;
    * a glob pattern (``data/*.ply``, ``data/**/*.ply``): the matching scans, filtered as for a folder;
    * a list file (``.lst``, or a ``.txt`` whose first data line is an existing path or not numbers):
      one path, folder or pattern a line, relative to the list file's folder; blank and ``#`` lines
      skipped; a listed file that does not exist is kept and becomes an error row;
    * a manifest: a ``.csv`` with a ``file`` column, entries as in a list file;
    * a ROS bag, or any other existing file: that file, whatever its suffix.

    Order: the inputs in the order given; a folder's or a pattern's scans sorted by path; a list
    file's in its order. An input that matches nothing raises :class:`InputError` naming it.
    """
    if isinstance(inputs, (str, Path)):
        inputs = [inputs]
    if not inputs:
        raise InputError("no inputs given")
    suffixes = _supported_suffixes()
    for text in inputs:
        yield from _expand_one(str(text), suffixes)


def expand_inputs(inputs: Sequence[str | Path] | str | Path) -> list[Path]:
    """``iter_inputs`` as a list; a scan named twice (same resolved path) is kept at its first place only."""
    seen: set[str] = set()
    out: list[Path] = []
    for path in iter_inputs(inputs):
        key = resolved(path)
        if key not in seen:
            seen.add(key)
            out.append(path)
    return out


def resolved(path: Path) -> str:
    """The absolute, symlink-free path as text (the identity of a scan)."""
    try:
        return str(path.resolve())
    except OSError:
        return os.path.abspath(path)


def iter_scans(paths: Sequence[str | Path] | Iterator[Path], topics: Sequence[str] = ()) -> Iterator[Scan]:
    """One :class:`Scan` per file, and one per frame of each ROS bag (``topics``: the bag topics to use).

    Duplicates are not dropped here (the journal keeps one row per key).
    """
    for item in paths:
        path = Path(item)
        key = resolved(path)
        if _is_bag(path):
            from ..io.rosbag import bag_frames

            for frame in bag_frames(path, topics):
                yield Scan(str(path), key, frame.topic, str(frame.timestamp_ns), frame.info_topic,
                           "" if frame.info_timestamp_ns is None else str(frame.info_timestamp_ns))
        else:
            yield Scan(str(path), key)


def unique_stems(paths: Sequence[Path]) -> list[str]:
    """A report name per scan: its stem, plus ``-<8 hex of the resolved path>`` where stems collide.

    Collisions are found case-insensitively, so the names also stay distinct on macOS and Windows.
    (A batch run applies the same rule through its journal, without holding the names.)
    """
    scans = [Scan(str(p), resolved(p)) for p in paths]
    count: dict[str, int] = {}
    for scan in scans:
        count[scan.stem().lower()] = count.get(scan.stem().lower(), 0) + 1
    return [s.stem() + ("-" + s.digest() if count[s.stem().lower()] > 1 else "") for s in scans]
