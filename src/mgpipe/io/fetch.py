"""Fetch CMU clips once from a mirror (a URL or a local folder): validated, atomic, with sha256s.

A mirror has the CMU site's layout: ``{subject}/{subject}.asf`` and
``{subject}/{subject}_{trial:02d}.amc``. Files land in ``DEST/{subject}/`` under the same names,
each only after it parsed (so an HTML error page or a truncated download never becomes an
input), and ``DEST/{subject}/SHA256SUMS`` records their sha256 (``sha256sum -c SHA256SUMS``
checks them).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import os
import socket
import stat
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator
from pathlib import Path

from ..core.errors import InputError
from ..core.skeleton import Skeleton
from .amc import parse_amc
from .asf import parse_asf
from .atomic import all_or_nothing, atomic_path, check_writable, same_file, write_text
from .limits import format_size, read_input
from .textinput import file_sha256

DEFAULT_MIRROR = "http://mocap.cs.cmu.edu/subjects"
MANIFEST = "SHA256SUMS"
LAYOUT = "{subject}/{subject}.asf and {subject}/{subject}_{trial:02d}.amc"


#: Largest file fetch keeps: CMU's longest AMC is a few MB; a mirror sending more (an endless
#: body) is refused once that much has arrived, before memory runs out.
MAX_BYTES = 100 * 10**6


def _number(text: str) -> bool:
    """ASCII digits only: ``'²'.isdigit()`` and ``'١٦'.isdigit()`` are true, as the parsers
    do not take them (``int('²')`` raises)."""
    return text.isascii() and text.isdigit()


def subject_id(subject: int | str) -> str:
    """CMU subject folder name: at least two digits ('7' → '07', '127' stays)."""
    s = str(subject).strip()
    if not _number(s):
        raise InputError.of_param(
            "subject", "expected a CMU subject number (e.g. 16)", f"found {s!r}"
        )
    return f"{int(s):02d}"


def asf_name(subject: int | str) -> str:
    s = subject_id(subject)
    return f"{s}/{s}.asf"


def amc_name(subject: int | str, trial: int | str) -> str:
    s = subject_id(subject)
    t = str(trial).strip()
    if not _number(t):
        raise InputError.of_param("trials", "expected a CMU trial number (e.g. 15)", f"found {t!r}")
    return f"{s}/{s}_{int(t):02d}.amc"


def is_url(mirror: str) -> bool:
    return urllib.parse.urlsplit(mirror).scheme in ("http", "https", "file", "ftp")


def source_of(mirror: str, rel: str) -> str:
    """Where ``rel`` lives on the mirror: a URL or a local path."""
    if is_url(mirror):
        return mirror.rstrip("/") + "/" + rel
    return str(Path(mirror) / rel)


def _resolve(host: str, port: int, timeout: float) -> None:
    """Look the host up with a deadline: urllib's timeout does not cover DNS, which can hang."""
    result: list[BaseException | None] = []

    def run() -> None:
        try:
            socket.getaddrinfo(host, port)
            result.append(None)
        except OSError as err:
            result.append(err)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(timeout)
    if not result:
        raise TimeoutError(f"name lookup of {host} timed out after {timeout:g} s")
    if result[0] is not None:
        raise result[0]


def _unreachable(src: str, why: str) -> InputError:
    return InputError(
        src,
        None,
        "expected a reachable CMU mirror",
        f"found {why}; offline, point cmu_mirror at a local copy laid out as {LAYOUT} "
        "(e.g. snakemake --config cmu_mirror=/path/to/cmu)",
    )


def read_source(
    mirror: str, rel: str, timeout: float = 10.0, max_bytes: int | None = None
) -> bytes:
    """The bytes of ``rel`` on the mirror; one clear InputError when it cannot be had. A URL's
    whole download (not each read) is given ``timeout`` seconds, and any body is refused past
    ``max_bytes``: a mirror trickling one byte a second or sending without end cannot keep
    fetch alive or fill memory."""
    src = source_of(mirror, rel)
    max_bytes = MAX_BYTES if max_bytes is None else max_bytes
    if not is_url(mirror):
        if not Path(mirror).is_dir():
            raise InputError(
                mirror,
                None,
                f"expected a mirror folder laid out as {LAYOUT}",
                "found no such folder",
            )
        return read_input(src, "this file on the local mirror", limit=max_bytes)
    parts = urllib.parse.urlsplit(src)
    deadline = time.monotonic() + timeout
    try:
        if parts.hostname:
            _resolve(
                parts.hostname, parts.port or (443 if parts.scheme == "https" else 80), timeout
            )
        with urllib.request.urlopen(src, timeout=timeout) as resp:  # noqa: S310 (http(s)/file only)
            return _read_body(resp, src, deadline, timeout, max_bytes)
    except urllib.error.HTTPError as err:
        raise InputError(
            src,
            None,
            "expected the mirror to serve this file",
            f"found HTTP {err.code} {err.reason}",
        ) from None
    except urllib.error.URLError as err:
        reason = err.reason
        if isinstance(reason, FileNotFoundError):
            raise InputError(
                src, None, "expected this file on the mirror", "found no such file"
            ) from None
        raise _unreachable(
            src, f"no connection ({getattr(reason, 'strerror', None) or reason})"
        ) from None
    except TimeoutError as err:
        why = str(err) or f"timed out after {timeout:g} s"
        if time.monotonic() >= deadline:
            why = f"the download took longer than the timeout, {timeout:g} s"
        raise _unreachable(src, f"no answer ({why})") from None
    except OSError as err:
        raise _unreachable(src, f"no connection ({err.strerror or err})") from None


def _read_body(resp, src: str, deadline: float, timeout: float, max_bytes: int) -> bytes:
    """The response's body, read as it arrives, each read waiting at most until ``deadline``."""
    length = resp.headers.get("Content-Length") if resp.headers else None
    if length is not None and length.strip().isascii() and length.strip().isdigit():
        if int(length) > max_bytes:
            raise _too_big(src, max_bytes, f"a Content-Length of {format_size(int(length))}")
    raw = getattr(getattr(resp, "fp", None), "raw", None)
    sock = getattr(raw, "_sock", None)  # the socket under http.client's reader, when it has one
    read = getattr(resp, "read1", None) or resp.read
    parts, got = [], 0
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        if sock is not None:
            sock.settimeout(left)
        block = read(1 << 16)
        if not block:
            return b"".join(parts)
        got += len(block)
        if got > max_bytes:
            raise _too_big(src, max_bytes, "more")
        parts.append(block)


def _too_big(src: str, max_bytes: int, found: str) -> InputError:
    return InputError(
        src, None, f"expected a CMU file of at most {format_size(max_bytes)}", f"found {found}"
    )


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """Serialise manifest updates from parallel fetch jobs of one subject.

    The lock file is opened without following a link and without truncating (``O_NOFOLLOW``, no
    ``O_TRUNC``), and must be a regular file: a link planted there is refused, never written
    through. Its content is never read or written; only the ``flock`` on it matters.
    """
    folder.mkdir(parents=True, exist_ok=True)
    lock = folder / f".{MANIFEST}.lock"
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    except OSError as err:
        why = "a symbolic link (remove it)" if err.errno == errno.ELOOP else err.strerror
        raise InputError(
            lock, None, "expected a lock file fetch can create", f"found {why}"
        ) from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise InputError(lock, None, "expected a regular lock file", "found something else")
        fcntl.flock(fd, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def read_manifest(folder: Path) -> dict[str, str]:
    """file name → sha256, from ``SHA256SUMS`` (``sha256sum`` format); a manifest that is not
    one (a link, binary data) is an InputError saying to delete it."""
    path = folder / MANIFEST
    if not path.exists() and not path.is_symlink():
        return {}
    if path.is_symlink() or not path.is_file():
        raise InputError(
            path, None, "expected a regular SHA256SUMS file", "found a link or a folder; delete it"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(
            path,
            None,
            "expected a text SHA256SUMS manifest",
            "found binary data; delete it and fetch again (files are re-checked)",
        ) from None
    out: dict[str, str] = {}
    for line in text.splitlines():
        digest, sep, name = line.partition("  ")
        if sep:
            out[name] = digest
    return out


def _fetch_one(
    mirror: str, rel: str, dest: Path, timeout: float, validate
) -> tuple[Path, str | None, bool]:
    """Download ``rel`` into ``dest`` unless it is already there with the recorded sha256.

    Returns (path, its sha256 to record or None when recorded already, whether downloaded).
    ``validate(path)`` parses the file and raises InputError. Inside ``all_or_nothing``
    (``fetch``) the download is put in place only with the command's other files.
    """
    target = dest / rel
    folder = target.parent
    src = source_of(mirror, rel)
    if not is_url(mirror) and same_file(target, src):
        raise InputError(
            target,
            None,
            "expected --dest to be another folder than the mirror",
            f"found it is the mirror's {src}",
        )
    if target.exists():
        known = read_manifest(folder).get(target.name)
        digest = file_sha256(target)
        if known == digest:
            return target, None, False
        if known is None:  # put there by hand: keep it if it parses, and record it
            validate(target)
            return target, digest, False
    data = read_source(mirror, rel, timeout)
    with atomic_path(target) as tmp:  # parsed before it is renamed into place
        tmp.write_bytes(data)
        try:
            validate(tmp)
        except InputError as err:
            raise InputError(src, err.line, err.expected, err.found) from None
    return target, sha256_bytes(data), True


def fetch(
    mirror: str,
    subject: int | str,
    trials: list[int | str],
    dest: str | os.PathLike,
    timeout: float = 10.0,
    log=print,
) -> list[Path]:
    """Make ``DEST/{subject}/`` hold the subject's ASF and the given trials' AMCs; return the paths.

    Present files whose sha256 matches the manifest are kept; everything else is downloaded and
    parsed (the AMC against the ASF). All or nothing: every argument is checked and the lock
    opened before the first download, and the files are put in place (with the manifest, under
    the lock) only once every one of them is had, so a refusal leaves none behind.
    """
    dest = Path(dest)
    rels = [asf_name(subject)] + [amc_name(subject, t) for t in trials]
    folder = dest / subject_id(subject)
    check_writable(folder, folder=True)
    with _locked(folder):  # a lock that cannot be had is refused before anything is fetched
        pass
    skeleton: list[Skeleton] = []

    def check_asf(p: Path) -> None:
        skeleton.append(parse_asf(p))

    def check_amc(p: Path) -> None:
        if not skeleton:
            skeleton.append(parse_asf(folder / Path(rels[0]).name))
        parse_amc(p, skeleton[0])

    out: list[Path] = []
    record: dict[str, str] = {}
    fetched: list[str] = []
    with all_or_nothing() as commit:
        for k, rel in enumerate(rels):
            path, digest, got = _fetch_one(
                mirror, rel, dest, timeout, check_amc if k else check_asf
            )
            out.append(path)
            if digest is not None:
                record[path.name] = digest
                if got:
                    fetched.append(f"fetched {source_of(mirror, rel)} → {path}")
        if record:
            with _locked(folder):
                entries = read_manifest(folder)
                entries.update(record)
                text = "".join(f"{d}  {n}\n" for n, d in sorted(entries.items()))
                write_text(folder / MANIFEST, text)
                commit()
    for line in fetched:
        log(line)
    return out
