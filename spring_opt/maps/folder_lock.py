"""One map at a time in a folder: an exclusive lock on ``DIR/.map.lock`` while a map writes there.

Two maps appending to the same map.csv would write every cell twice under two headers, and a
``--resume`` beside a running map would rewrite the file under it. So a map takes the lock before it
reads or writes anything in its folder, and a second one is refused in one line naming the holder.

The lock is ``flock`` on the file: the kernel drops it when the holder's process ends, however it
ends (SIGKILL included), so a lock never outlives its map; a lock file left by a killed map is
simply taken by the next. The holder's pid is written in the file for the message only. Whether a
map is still running (``is_locked``) is asked of the lock, not of a pid that may have been reused.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import SpringOptError

try:
    import fcntl
except ImportError:  # not POSIX: no lock (the maps run as before)
    fcntl = None

LOCK_NAME = ".map.lock"


class FolderLock:
    """The exclusive lock of one map on its folder; ``release`` removes the lock file and unlocks."""

    def __init__(self, path: Path, fd: int | None):
        self.path, self._fd = path, fd

    @classmethod
    def acquire(cls, folder, flag: str = "--out") -> FolderLock:
        """Lock ``folder`` (it exists) for this process, or SpringOptError naming ``flag`` when another
        map holds it or the folder cannot be written."""
        path = Path(folder) / LOCK_NAME
        if fcntl is None:
            return cls(path, None)
        while True:
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise SpringOptError(f"{flag} {folder}: cannot write there ({exc.strerror})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = _holder(fd)
                os.close(fd)
                raise SpringOptError(f"{flag} {folder}: another map is writing there{holder}; wait for it to "
                                     f"end, or choose another folder") from None
            try:  # the holder may have removed the file between our open and our flock: lock the one there
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                return cls(path, fd)
            os.close(fd)

    def release(self) -> None:
        """Remove the lock file (while still holding it: no other map can lock the old file) and unlock."""
        if self._fd is None:
            return
        try:
            if os.stat(self.path).st_ino == os.fstat(self._fd).st_ino:
                os.unlink(self.path)
        except OSError:
            pass  # gone already: nothing of ours to remove
        os.close(self._fd)
        self._fd = None


def _holder(fd: int) -> str:
    """' (pid N)' from the lock file, '' if it does not say."""
    try:
        text = os.pread(fd, 32, 0).decode("ascii").strip()
    except (OSError, UnicodeDecodeError):
        return ""
    return f" (pid {text})" if text.isdigit() else ""


def is_locked(folder) -> bool:
    """Whether a map (in this or another process) holds ``folder``'s lock now."""
    if fcntl is None:
        return False
    try:
        fd = os.open(Path(folder) / LOCK_NAME, os.O_RDONLY)
    except OSError:
        return False  # no lock file: no map runs there
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)  # closing drops the shared lock taken to ask
    return False
