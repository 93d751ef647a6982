"""How much an input may take: where a file is expected only a regular file is read (a device,
a FIFO or a socket can be endless: ``/dev/zero``, a pipe), never more than its size at opening,
and nothing that cannot fit in the memory this process may still use.
"""

from __future__ import annotations

import os
import resource
import stat

from ..core.errors import InputError

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISCHR, "a character device (not a regular file)"),
    (stat.S_ISBLK, "a block device (not a regular file)"),
    (stat.S_ISFIFO, "a pipe (FIFO, not a regular file)"),
    (stat.S_ISSOCK, "a socket (not a regular file)"),
)


def not_regular(mode: int) -> str | None:
    """What a file of this ``st_mode`` is when it is not a regular file (for 'found …')."""
    if stat.S_ISREG(mode):
        return None
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


def open_regular(path: str | os.PathLike, what: str) -> tuple[int, os.stat_result]:
    """An open descriptor of the regular file at ``path`` and its stat, else one InputError
    ``expected <what>, found …``. Opened without blocking (a FIFO with no writer would hang the
    open itself) and checked after opening, so nothing can be swapped in between."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise InputError(path, None, f"expected {what}", "found no such file") from None
    except IsADirectoryError:
        raise InputError(path, None, f"expected {what}", "found a folder") from None
    except OSError as err:
        why = err.strerror or str(err)
        raise InputError(path, None, f"expected {what}", f"found it unreadable ({why})") from None
    st = os.fstat(fd)
    kind = not_regular(st.st_mode)
    if kind is not None:
        os.close(fd)
        raise InputError(path, None, f"expected {what}", f"found {kind}")
    return fd, st


def check_regular(path: str | os.PathLike, what: str) -> os.stat_result:
    """The stat of ``path`` when it is a regular file (``open_regular``'s rule), else the error."""
    fd, st = open_regular(path, what)
    os.close(fd)
    return st


def available_memory() -> int:
    """Bytes this process may still allocate: the smaller of the system's available memory (and
    free swap) and what is left under an address-space limit (``prlimit --as``)."""
    free = None
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            info = {k: v for k, _, v in (ln.partition(":") for ln in fh)}
        free = (int(info["MemAvailable"].split()[0]) + int(info["SwapFree"].split()[0])) << 10
    except (OSError, KeyError, ValueError, IndexError):
        pass
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        try:
            with open("/proc/self/statm", encoding="ascii") as fh:
                used = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        except (OSError, ValueError, IndexError):
            used = 0
        left = max(soft - used, 0)
        free = left if free is None else min(free, left)
    return free if free is not None else 1 << 62


def format_size(n: float) -> str:
    """``1.2 GB``: a byte count for a message."""
    for unit in ("B", "KB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return f"{n:.1f} PB"


def check_memory(path: str | os.PathLike, nbytes: int, what: str) -> None:
    """Refuse, before allocating, ``nbytes`` (what ``what`` needs) that memory cannot hold."""
    free = available_memory()
    if nbytes > free:
        raise InputError(
            path,
            None,
            f"expected {what} that fits in memory",
            f"found it needs {format_size(nbytes)}, {format_size(free)} available",
        )


def read_input(path: str | os.PathLike, what: str, limit: int | None = None) -> bytes:
    """The bytes of the regular file at ``path`` (``open_regular``), at most its size when
    opened; refused when larger than ``limit`` bytes or than the memory left."""
    fd, st = open_regular(path, what)
    try:
        size = st.st_size
        if limit is not None and size > limit:
            raise InputError(
                path,
                None,
                f"expected {what} of at most {format_size(limit)}",
                f"found {format_size(size)}",
            )
        check_memory(path, size, what)
        os.set_blocking(fd, True)
        parts, got = [], 0
        while got < size:
            block = os.read(fd, min(size - got, 1 << 24))
            if not block:
                break  # shrank while read: what is there
            parts.append(block)
            got += len(block)
        return b"".join(parts)
    except OSError as err:
        why = err.strerror or str(err)
        raise InputError(path, None, f"expected {what}", f"found it unreadable ({why})") from None
    finally:
        os.close(fd)
