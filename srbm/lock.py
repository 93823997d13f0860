"""One writer per directory: an OS file lock (``fcntl.flock``) held for a whole job.

The lock file ``<dir>/.lock`` names its holder (pid, host, start time, command) so that a second
writer can say who it waits for. The OS drops the lock when the holder exits or is killed, so a
crashed job never leaves a directory locked.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from srbm.errors import Busy

LOCK_NAME = ".lock"


def _holder(path: Path) -> str:
    try:
        info = json.loads(path.read_text() or "{}")
    except (OSError, ValueError):
        return "another process"
    if not isinstance(info, dict) or info.get("pid") is None:   # taken, its details not yet written
        return "another process"
    return (f"pid {info.get('pid')} on {info.get('host')} since {info.get('since')}"
            f" ({' '.join(info.get('argv', []))[:120]})")


@contextmanager
def directory_lock(directory: str | os.PathLike, timeout_s: float = 0.0, poll_s: float = 0.5):
    """Hold ``<directory>/.lock`` for the ``with`` block.

    A second writer waits up to ``timeout_s`` seconds (printing once whom it waits for), then
    raises :class:`~srbm.errors.Busy` naming the holder."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / LOCK_NAME
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        deadline = time.monotonic() + max(float(timeout_s), 0.0)
        told = False
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    raise Busy(f"{directory} is being written by {_holder(path)}; "
                               "wait for it, or give this job another directory") from None
                if not told:
                    print(f"srbm: waiting for {directory}: it is being written by {_holder(path)}",
                          file=sys.stderr)
                    told = True
                time.sleep(poll_s)
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "since": time.strftime("%Y-%m-%dT%H:%M:%S"), "argv": sys.argv}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
        yield path
    finally:
        os.close(fd)  # closing the descriptor releases the lock
