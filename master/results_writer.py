"""The writer process of a run: appends rows to ``results.csv``, replaces ``summary.json``, as the run goes.

The stepping loop must not pay for text: formatting one row of the crane system (50 columns, each the
shortest ``repr`` that reads back as the same float64) costs about 20 us, a fifth of a 100 us step. So the
master hands blocks of raw float64 rows to this process through a pipe
(:class:`master.observer.ResultStream`); this process formats them, appends them to ``results.csv`` and
hands them to the operating system at once, on the other core. Because it writes what it was given, a
master killed by SIGKILL loses only the rows it had not handed over yet (at most
:data:`master.observer.FLUSH_INTERVAL_S` of wall time): this process reads to the end of the pipe, writes
every whole block and exits.

It is started as ``python -I -S results_writer.py RESULTS SUMMARY WIDTH INTEGER_COLUMNS START`` and uses the
standard library only, so it starts in a few tens of milliseconds and does not depend on the master's
environment. ``START`` is ``new`` (write the file afresh) or a byte offset (keep that many bytes of an
existing file and append after them: a resumed run). While it runs it holds an exclusive ``flock`` on
``results.csv``, so that no second run writes into the same file. It ignores SIGINT, SIGTERM and SIGHUP (a
terminal sends them to the whole process group): the master takes the first two between steps and then
closes the pipe, and a master that dies of any signal closes it too, which ends this process after the
last rows.

Messages on stdin: a kind byte and a payload length (:data:`MESSAGE_HEADER`), then the payload.
``R`` rows: ``WIDTH`` native float64 values per row; ``T`` text to append as it is (the header line);
``S`` summary: JSON text, written to ``SUMMARY`` atomically (a temporary file in the same folder, then a
rename); ``C`` checkpoint: JSON text of an object with a ``"file"`` entry (the path to write it to), written
the same way once the rows before it are on disk, with ``results_bytes`` (the size of ``results.csv`` up
to them) added. The first line on stdout is ``ready`` once the file is locked and open; anything else is
an error message, and the process ends with 1.
"""

from __future__ import annotations

import fcntl
import json
import os
import secrets
import signal
import struct
import sys
import time
from collections.abc import Iterable, Sequence

MESSAGE_HEADER = struct.Struct("<cQ")
ROWS, TEXT, SUMMARY, CHECKPOINT = b"R", b"T", b"S", b"C"
SYNC_INTERVAL_S = 1.0  # fsync results.csv at most this often (a power cut loses at most that much more)


def csv_header(labels: Iterable[str]) -> str:
    """The header line of an FMI cross-check CSV: every name quoted, ``time`` first."""
    return ",".join(f'"{name}"' for name in ["time", *labels]) + "\n"


def format_rows(values: Sequence[float], width: int, integer_columns: Sequence[int]) -> str:
    """Rows of ``width`` values (one flat sequence) as CSV lines, each ending with a newline.

    Reals are written with ``repr``, the shortest text that reads back as the same float64, so the file is an
    exact record of the run and identical runs give identical files; the columns of ``integer_columns``
    (Integer and Boolean variables) are written as integers.
    """
    lines = []
    for start in range(0, len(values), width):
        row = list(values[start : start + width])
        for index in integer_columns:
            row[index] = int(row[index])
        lines.append(",".join(map(repr, row)))
    return "\n".join(lines) + "\n" if lines else ""


def write_atomically(path: str, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file ``.NAME.RANDOM.tmp`` beside it and a rename.

    The temporary file gets the mode the umask gives (tempfile.mkstemp would make it 0600).
    """
    folder, name = os.path.split(path)
    while True:
        temporary = os.path.join(folder, f".{name}.{secrets.token_hex(4)}.tmp")
        try:
            handle = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            continue
    try:
        with os.fdopen(handle, "w", encoding="utf-8", newline="\n") as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise


def _write_all(handle: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(handle, view) :]


def _read_exactly(stream, size: int) -> bytes | None:
    """``size`` bytes, or None at the end of the input (a message cut short counts as the end)."""
    chunks, missing = [], size
    while missing:
        chunk = stream.read(missing)
        if not chunk:
            return None
        chunks.append(chunk)
        missing -= len(chunk)
    return b"".join(chunks)


def open_locked(path: str, start: str) -> int:
    """Open ``path`` for writing under an exclusive lock; keep the first ``start`` bytes (``new``: none)."""
    handle = os.open(path, os.O_WRONLY | os.O_CREAT, 0o666)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(handle)
        raise RuntimeError("another run is writing into this file (it holds its lock)") from None
    keep = 0 if start == "new" else int(start)
    os.ftruncate(handle, keep)
    os.lseek(handle, keep, os.SEEK_SET)
    return handle


def run(results: str, summary: str, width: int, integer_columns: list[int], start: str) -> int:
    """Serve the messages on stdin until its end; the exit code."""
    for number in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # the master decides; EOF ends this
        signal.signal(number, signal.SIG_IGN)
    try:
        handle = open_locked(results, start)
    except (OSError, RuntimeError, ValueError) as error:
        print(f"cannot write there: {error}", flush=True)
        return 1
    print("ready", flush=True)
    source = sys.stdin.buffer
    written = os.lseek(handle, 0, os.SEEK_CUR)
    synced_at = time.monotonic()
    try:
        while True:
            header = _read_exactly(source, MESSAGE_HEADER.size)
            if header is None:
                break
            kind, length = MESSAGE_HEADER.unpack(header)
            payload = _read_exactly(source, length)
            if payload is None:
                break
            if kind == ROWS:
                text = format_rows(memoryview(payload).cast("d").tolist(), width, integer_columns)
                data = text.encode("utf-8")
                _write_all(handle, data)
                written += len(data)
                if time.monotonic() - synced_at >= SYNC_INTERVAL_S:
                    os.fsync(handle)
                    synced_at = time.monotonic()
            elif kind == TEXT:
                _write_all(handle, payload)
                written += len(payload)
            elif kind == SUMMARY:
                write_atomically(summary, payload.decode("utf-8"))
            elif kind == CHECKPOINT:
                os.fsync(handle)  # the rows the checkpoint counts are on disk before it is
                content = json.loads(payload)
                content["results_bytes"] = written
                write_atomically(content["file"], json.dumps(content, indent=1) + "\n")
            else:
                raise ValueError(f"unknown message kind {kind!r}")
        os.fsync(handle)
    except (OSError, ValueError) as error:
        print(f"cannot write {results}: {error}", file=sys.stderr, flush=True)
        return 1
    finally:
        os.close(handle)
    return 0


if __name__ == "__main__":
    results_path, summary_path, width_text, integers_text, start_text = sys.argv[1:6]
    sys.exit(run(results_path, summary_path, int(width_text), json.loads(integers_text), start_text))
