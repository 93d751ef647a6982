"""Outputs written safely: write-then-rename, never onto an input, never partial.

- ``atomic_path`` yields a temporary path beside the output (``.NAME.PID.XXXXXXXX.tmp``) and
  renames it onto the output only when the block succeeds; on failure (a full disk included) the
  temp file is removed, and temp files of ours that a killed process left beside the output are
  removed by the next successful write of it.
- ``check_outputs`` refuses, before any work, an output that resolves to an input of the command
  (the same name, ``./x/../``, a symbolic or hard link) or to another output, and an output that
  cannot be written (an existing folder, a path under a file, a read-only folder).
- ``all_or_nothing`` groups a command's outputs: all put in place when it succeeds, none when
  it fails (``render``'s figures, ``fetch``'s files).
- ``deferred_interrupt`` holds Ctrl-C back while HDF5 works, so it is raised where it can be, not
  swallowed inside h5py's cleanup callbacks (which would finish and keep the output).
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import os
import re
import shutil
import signal
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path

from ..core.errors import InputError
from .limits import format_size

_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


def disk_full(err: BaseException) -> bool:
    """Whether an error is a full disk (or quota, or file size limit)."""
    if isinstance(err, OSError) and err.errno in _FULL:
        return True
    return isinstance(err, OSError | RuntimeError) and "No space left on device" in str(err)


def disk_full_error(path: str | os.PathLike) -> InputError:
    return InputError(path, None, "expected room on the disk to write it", "found the disk full")


def _write_error(path: Path, err: OSError, doing: str) -> InputError:
    why = err.strerror or str(err)
    return InputError(path, None, f"expected to be able to {doing}", f"found {why}")


def stale_temp_files(path: str | os.PathLike) -> list[Path]:
    """Temp files of ours beside ``path`` whose writer is gone (killed before it could remove
    them): ``.NAME.PID.XXXXXXXX.tmp`` with PID no longer running on this host, or the
    pid-less ``.NAME.XXXXXXXX.tmp`` of earlier versions."""
    path = Path(path)
    pat = re.compile(r"\." + re.escape(path.name) + r"\.(?:(\d+)\.)?[a-z0-9_]{8}\.tmp")
    out = []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return []
    for e in entries:
        m = pat.fullmatch(e.name)
        if not m:
            continue
        if m.group(1) is not None and _alive(int(m.group(1))):
            continue
        out.append(Path(e.path))
    return out


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block
    succeeds. Failures to create, fill or rename it are InputErrors naming ``path``."""
    path = Path(path)
    check_writable(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(
            prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent
        )
        os.close(fd)
    except OSError as err:
        raise _write_error(path, err, "create a file in its folder") from None
    tmp_path = Path(tmp)
    try:
        yield tmp_path
    except BaseException as err:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        if disk_full(err):
            raise disk_full_error(path) from None
        raise
    group = _GROUP.get()
    if group is not None:  # inside ``all_or_nothing``: put in place with the others
        group.append((tmp_path, path))
        return
    _put_in_place(tmp_path, path)


def _put_in_place(tmp_path: Path, path: Path) -> None:
    try:
        os.chmod(tmp_path, 0o644)
        os.replace(tmp_path, path)
    except OSError as err:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise _write_error(path, err, "put the finished file in place") from None
    for stale in stale_temp_files(path):
        with contextlib.suppress(OSError):
            stale.unlink()


#: The finished temp files (temp, output) of the innermost ``all_or_nothing`` block, if any.
_GROUP: contextvars.ContextVar[list[tuple[Path, Path]] | None] = contextvars.ContextVar(
    "mgpipe_output_group", default=None
)


@contextlib.contextmanager
def all_or_nothing() -> Iterator[Callable[[], None]]:
    """Every ``atomic_path`` output finished inside the block is put in place only when the
    whole block succeeds (or at ``commit()``, which it yields, e.g. under a lock); a failure
    removes them all, so a refused command leaves none of its outputs, not only no partial one.
    Nested blocks join the outermost."""
    if _GROUP.get() is not None:
        yield lambda: None
        return
    pending: list[tuple[Path, Path]] = []
    token = _GROUP.set(pending)

    def commit() -> None:
        done = list(pending)
        pending.clear()
        for k, (tmp_path, path) in enumerate(done):
            try:
                _put_in_place(tmp_path, path)
            except BaseException:
                pending.extend(done[k + 1 :])
                raise

    try:
        yield commit
        _GROUP.reset(token)
        token = None
        commit()
    finally:
        if token is not None:
            _GROUP.reset(token)
        for tmp_path, _ in pending:
            with contextlib.suppress(OSError):
                tmp_path.unlink()


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Atomically write a binary (or already encoded) file."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | os.PathLike, text: str) -> None:
    """Atomically write a text file with ``\\n`` line ends (byte-identical on every platform)."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)


# --------------------------------------------------------------------------------------------
# before any work: outputs that would destroy an input or cannot be written


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether two paths name the same file: same inode when both exist (hard links too), else
    the same resolved path (symbolic links and ``..`` followed)."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        pass
    try:
        return os.path.realpath(a) == os.path.realpath(b)
    except (OSError, ValueError):
        return False


def check_writable(path: str | os.PathLike, folder: bool = False) -> None:
    """Refuse an output path that cannot be written: an existing folder (or, for ``folder``,
    an existing file), a path under a file, or a read-only folder."""
    path = Path(path)
    if folder:
        if path.exists() and not path.is_dir():
            raise InputError(path, None, "expected a folder to write into", "found a file")
    elif path.is_dir():
        raise InputError(path, None, "expected a file to write", "found a folder")
    anc = path if folder else path.parent
    while not anc.exists() and anc != anc.parent:
        if anc.is_symlink():
            raise InputError(path, None, "expected a folder for it", f"found {anc} a broken link")
        anc = anc.parent
    if not anc.is_dir():
        raise InputError(path, None, "expected a folder for it", f"found {anc} is a file")
    if not os.access(anc, os.W_OK | os.X_OK, effective_ids=os.access in os.supports_effective_ids):
        raise InputError(
            path, None, "expected a writable folder for it", f"found {anc} not writable"
        )


def check_outputs(
    inputs: Iterable[str | os.PathLike | None],
    outputs: Mapping[str, str | os.PathLike | None],
    folders: Iterable[str] = (),
) -> None:
    """Refuse outputs that resolve to an input or to each other, or cannot be written.

    ``outputs`` maps a label (the option, e.g. ``-o``) to a path; labels in ``folders`` are
    output folders (their files are listed separately when they are known).
    """
    ins = [str(p) for p in inputs if p is not None]
    outs = [(k, str(v)) for k, v in outputs.items() if v is not None]
    folders = set(folders)
    for k, out in outs:
        for src in ins:
            if same_file(out, src):
                raise InputError(
                    out,
                    None,
                    f"expected {k} to name a new file, not an input of the command",
                    f"found it is the input {src} (refused: writing would destroy it)",
                )
    for i, (k, out) in enumerate(outs):
        for k2, out2 in outs[:i]:
            if same_file(out, out2):
                raise InputError(
                    out, None, f"expected {k} and {k2} to name different files", "found one"
                )
    for k, out in outs:
        check_writable(out, folder=k in folders)


def check_room(path: str | os.PathLike, nbytes: int, what: str) -> None:
    """Refuse up front an output of ``nbytes`` (an estimate) that the disk under ``path`` cannot
    hold; ``what`` says what the estimate is, for the message."""
    path = Path(path)
    anc = path.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    try:
        free = shutil.disk_usage(anc).free
    except OSError:
        return
    if nbytes > free:
        raise InputError(
            path,
            None,
            f"expected room for {format_size(nbytes)} ({what})",
            f"found {format_size(free)} free on {anc}",
        )


# --------------------------------------------------------------------------------------------
# interruption


class deferred_interrupt:  # noqa: N801 (used like a function: ``with deferred_interrupt() as g``)
    """Hold SIGINT back inside the block; ``check()`` raises it at a safe point, and leaving the
    block raises it if it came. Only in the main thread (elsewhere signals are not ours)."""

    def __init__(self) -> None:
        self.pending = False
        self._previous = None

    def _handler(self, signum: int, frame: object) -> None:
        self.pending = True

    def __enter__(self) -> deferred_interrupt:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def check(self) -> None:
        if self.pending:
            self.pending = False
            raise KeyboardInterrupt

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        if self.pending and exc_type is None:
            raise KeyboardInterrupt
