"""The append-only JSONL journal of finished tasks: nothing done is lost, a rerun resumes.

The first line is a header, ``{"graspkit_journal": 1, "fingerprint": ...}``; every further line is
one finished task, ``{"key": ..., "result": ...}``, appended and flushed the moment the task
finishes.  A process killed mid-write leaves at most one unparsable last line, which
:class:`Journal` drops when it resumes.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from ..errors import InvalidParameterError

__all__ = ["Journal", "read_journal", "JOURNAL_VERSION"]

#: Version of the journal's line format (the header's ``graspkit_journal`` value).
JOURNAL_VERSION = 1


def _line(obj: Any) -> bytes:
    return (json.dumps(obj, separators=(",", ":"), allow_nan=True) + "\n").encode()


def read_journal(path: str | os.PathLike) -> tuple[str, dict[str, Any]]:
    """The fingerprint and the ``{key: result}`` of a journal file.

    Lines that do not parse (a write cut short by a kill) are skipped; a later line for the same key
    wins.

    Raises
    ------
    InvalidParameterError
        If the file has no journal header.
    """
    p = Path(path)
    done: dict[str, Any] = {}
    fingerprint = None
    with open(p, "rb") as fh:
        for raw in fh:
            try:
                rec = json.loads(raw)
            except (json.JSONDecodeError, UnicodeDecodeError):
                continue
            if not isinstance(rec, dict):
                continue
            if fingerprint is None:
                if rec.get("graspkit_journal") != JOURNAL_VERSION:
                    break
                fingerprint = str(rec.get("fingerprint", ""))
            elif "key" in rec and "result" in rec:
                done[str(rec["key"])] = rec["result"]
    if fingerprint is None:
        raise InvalidParameterError(f"{p} is not a graspkit task journal (version {JOURNAL_VERSION} header missing)")
    return fingerprint, done


class Journal:
    """Append-only record of finished tasks (one JSON line per task).

    Parameters
    ----------
    path : path-like
        The ``.jsonl`` file; its folder is created if missing.
    fingerprint : str
        What the results depend on besides the task key (seed, parameters).  Resuming a journal
        written with another fingerprint raises, so results of different runs never mix.
    resume : bool
        True: keep the tasks already in ``path`` (:attr:`done`) and append to it.  False (or no
        file yet): start a new journal, replacing any old one atomically.

    Attributes
    ----------
    done : dict of str to object
        Results (as JSON values) of the tasks already finished, by key.
    """

    def __init__(self, path: str | os.PathLike, *, fingerprint: str = "", resume: bool = False) -> None:
        from ..cloud.io import atomic_write_bytes

        self.path = Path(path)
        self.fingerprint = str(fingerprint)
        self.done: dict[str, Any] = {}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if resume and self.path.exists():
            old, self.done = read_journal(self.path)
            if old != self.fingerprint:
                raise InvalidParameterError(
                    f"journal {self.path} was written by another run (fingerprint {old!r}, this run "
                    f"{self.fingerprint!r}); remove it or run without resume")
        # Rewrite the valid lines atomically, so a cut-off last line never merges with the next one.
        body = [_line({"graspkit_journal": JOURNAL_VERSION, "fingerprint": self.fingerprint})]
        body += [_line({"key": k, "result": v}) for k, v in self.done.items()]
        atomic_write_bytes(self.path, b"".join(body))
        self._fh = open(self.path, "ab")

    def append(self, key: str, result: Any) -> None:
        """Record one finished task (written and flushed at once)."""
        self._fh.write(_line({"key": str(key), "result": result}))
        self._fh.flush()

    def close(self) -> None:
        """Flush to disk and close the file."""
        if not self._fh.closed:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()

    def __enter__(self) -> "Journal":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
