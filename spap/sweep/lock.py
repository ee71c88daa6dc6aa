"""One run per directory: a run holds an exclusive lock on ``DIR/.spap.lock`` while it writes there.

The lock is an ``flock`` on the file, which the kernel drops when the holding process ends however it
ends, so a lock left by a killed run never blocks a later ``resume=true``: only a live run does.
"""

from __future__ import annotations

import fcntl
import os
import socket
from pathlib import Path
from typing import IO

from spap.errors import UserError

LOCK_FILE = ".spap.lock"


class RunLock:
    """``with RunLock(run_dir, "sweep"):`` refuses at once if a live run holds ``run_dir``."""

    def __init__(self, run_dir: Path, what: str) -> None:
        self.path = Path(run_dir) / LOCK_FILE
        self.what = what
        self._file: IO[str] | None = None

    def __enter__(self) -> RunLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        handle = open(self.path, "a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another run"
            handle.close()
            raise UserError(
                f"hydra.run.dir={str(self.path.parent)!r} is not allowed: {holder} is writing there now; "
                "wait for it to finish, or choose another hydra.run.dir"
            ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"a {self.what} (pid {os.getpid()} on {socket.gethostname()})\n")
        handle.flush()
        self._file = handle
        return self

    def __exit__(self, *exc: object) -> None:
        if self._file is not None:
            self.path.unlink(missing_ok=True)
            fcntl.flock(self._file, fcntl.LOCK_UN)
            self._file.close()
            self._file = None

    @classmethod
    def check_free(cls, run_dir: Path) -> None:
        """Raise the same UserError now if a live run holds ``run_dir`` (before Hydra writes there)."""
        if (Path(run_dir) / LOCK_FILE).is_file():
            with cls(run_dir, "check"):
                pass
