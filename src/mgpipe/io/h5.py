"""How every mgpipe HDF5 file (clip, segments, distances; layouts in docs/formats.md) is written
and read.

Written: each dataset chunked with the ``fletcher32`` checksum (strings as fixed-length UTF-8, so
they are inside the checksummed chunks too), the file built in memory and written atomically
(``write_h5``) — HDF5 itself may crash on a full disk; a plain write fails cleanly. Read: through
``open_h5``, whose datasets and attributes turn a missing name or a corrupt chunk into one
InputError naming the file, the dataset and the rule that rebuilds it.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
from collections.abc import Iterator

import h5py
import numpy as np

from .. import __version__
from ..core.errors import InputError
from .atomic import deferred_interrupt, write_bytes
from .limits import check_memory, check_regular

#: Layout version of every mgpipe HDF5 file (clip, segments, distances): 2 = every dataset chunked
#: with fletcher32, strings fixed-length UTF-8 (docs/formats.md). Files of another version are
#: refused with the rule that rebuilds them.
FORMAT_VERSION = 2
#: Frames per chunk of the per-frame arrays, stored uncompressed: measured by
#: benchmarks/bench_compression.py (README "Cached files"), gzip 1 with shuffle kept 1/1.31 of the
#: bytes but wrote 13× and read 2.2× slower (the per-frame floats barely compress), and chunks
#: of 240 frames (8 segments of 30) read a random segment 4× faster than 1024 at the same size.
FRAME_CHUNK = 240
#: The workflow rule (= the mgpipe command) that makes each kind of file, for "rebuild it" hints.
RULES = {"mgpipe-clip": "convert", "mgpipe-segments": "segment", "mgpipe-distances": "distances"}


def string_array(values: list[str]) -> np.ndarray:
    """(n,) object array of str, which ``write_dataset`` stores as UTF-8 strings."""
    return np.array(values, dtype=object)


def write_dataset(
    h5: h5py.Group,
    name: str,
    data: np.ndarray,
    by_frames: bool = False,
    chunks: tuple[int, ...] | None = None,
) -> h5py.Dataset:
    """One dataset the way every mgpipe file stores it: no timestamps (so equal inputs give equal
    bytes), chunked with the fletcher32 checksum (a scalar becomes shape (1,)), strings (object
    or str arrays) as fixed-length UTF-8, and ``by_frames`` arrays in chunks of ``FRAME_CHUNK``
    frames, uncompressed (``FRAME_CHUNK``'s note). Empty dimensions are resizable (a chunk cannot
    be empty)."""
    data = np.asarray(data)
    if data.dtype == object or data.dtype.kind == "U":
        enc = [str(v).encode("utf-8") for v in data.ravel().tolist()]
        data = np.array(enc, dtype=f"S{max([1] + [len(b) for b in enc])}").reshape(data.shape)
    if data.ndim == 0:
        data = data.reshape(1)
    return h5.create_dataset(name, data=data, **_layout(data.shape, by_frames, chunks))


def frames_dataset(
    h5: h5py.Group, name: str, shape: tuple[int, ...], dtype: np.dtype | type
) -> h5py.Dataset:
    """An empty per-frame dataset laid out as ``write_dataset(…, by_frames=True)`` lays out one
    of this shape, filled in slices by a stage that streams its frames (the segment stage never
    holds every clip at once)."""
    return h5.create_dataset(name, shape=shape, dtype=dtype, **_layout(shape, True, None))


def _layout(shape: tuple[int, ...], by_frames: bool, chunks: tuple[int, ...] | None) -> dict:
    kw: dict = {"track_times": False, "fletcher32": True}
    if chunks is None:
        top = min(shape[0], FRAME_CHUNK) if by_frames else shape[0]
        chunks = (max(top, 1),) + tuple(max(k, 1) for k in shape[1:])
    kw["chunks"] = chunks
    kw["maxshape"] = tuple(None if k == 0 else k for k in shape)
    return kw


_MEMORY_FILES = itertools.count()


@contextlib.contextmanager
def write_h5(path: str | os.PathLike) -> Iterator[h5py.File]:
    """An HDF5 file built in memory, written to ``path`` atomically when the block succeeds.

    HDF5 can crash (SIGSEGV) when the disk fills under it, which would leave a temp file; built in
    memory, the file's bytes go to disk in one plain write whose failure is a clean error (and
    the output's size is that of the data, already in memory). Ctrl-C is held back meanwhile and
    raised afterwards, never swallowed by h5py's cleanup callbacks.
    """
    with deferred_interrupt():
        h5 = h5py.File(
            f"mgpipe-{os.getpid()}-{next(_MEMORY_FILES)}.h5",
            "w",
            driver="core",
            backing_store=False,
            track_order=False,
        )
        try:
            yield h5
            h5.flush()
            image = h5.id.get_file_image()
        finally:
            h5.close()
    write_bytes(path, image)


def _text(v: object, where: str) -> str:
    if isinstance(v, bytes | np.bytes_):
        try:
            return bytes(v).decode("utf-8")
        except UnicodeDecodeError:
            raise ValueError(f"{where} is not UTF-8") from None
    return str(v)


def str_list(ds: CheckedDataset | h5py.Dataset) -> list[str]:
    """A 1-D string dataset back as ``list[str]``."""
    return [_text(v, ds.name) for v in ds[()].tolist()]


def str_scalar(ds: CheckedDataset | h5py.Dataset) -> str:
    """A text dataset (one string, stored as shape (1,) or as a scalar) back as ``str``."""
    value = ds[()]
    if isinstance(value, np.ndarray):
        value = value.reshape(-1)[0] if value.size else b""
    return _text(value, ds.name)


class H5Input:
    """An mgpipe HDF5 file open for reading (``open_h5``): ``h5[name]`` and ``h5.attrs[key]``
    behave like h5py's, but a missing name or a corrupt chunk is one InputError naming the file,
    the dataset and the rule that rebuilds it (``snakemake --forcerun <rule>``)."""

    def __init__(self, h5: h5py.File, path: str, kind: str, rule: str) -> None:
        self.h5, self.path, self.kind, self.rule = h5, path, kind, rule
        self.attrs = CheckedAttrs(self, h5.attrs, "")

    def rebuild(self) -> str:
        return f"rebuild it (snakemake --forcerun {self.rule})"

    def missing(self, what: str) -> InputError:
        return InputError(
            self.path,
            None,
            f"expected {what} in this {self.kind} file",
            f"found none; {self.rebuild()}",
        )

    def corrupt(self, name: str, why: str) -> InputError:
        return InputError(self.path, None, f"corrupt dataset '{name}' ({why})", self.rebuild())

    def foreign(self, name: str, what: str) -> InputError:
        return InputError(
            self.path,
            None,
            f"expected every object of this {self.kind} file stored inside it (mgpipe reads no "
            "other file through an HDF5 file)",
            f"found '{name}' is {what}: refused",
        )

    def oversized(self, name: str, found: str) -> InputError:
        return InputError(
            self.path,
            None,
            f"expected dataset '{name}' stored whole (mgpipe writes every chunk)",
            f"found {found}; {self.rebuild()}",
        )

    def __getitem__(self, name: str) -> CheckedDataset:
        try:
            obj = self.h5[name]
        except KeyError:
            raise self.missing(f"dataset '{name}'") from None
        except OSError as err:
            raise self.corrupt(name, _reason(err)) from None
        if not isinstance(obj, h5py.Dataset):
            raise self.missing(f"dataset '{name}' (found a group)")
        return CheckedDataset(self, obj, name)

    def __contains__(self, name: str) -> bool:
        return name in self.h5

    def close(self) -> None:
        self.h5.close()

    def __enter__(self) -> H5Input:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _reason(err: BaseException) -> str:
    text = str(err)
    if "letcher" in text or "checksum" in text:
        return "checksum mismatch"
    if "filter returned failure" in text:
        return "a chunk does not decode"
    return " ".join(text.split())[:80]


class CheckedAttrs:
    """``attrs`` of an ``H5Input``: a missing key is the typed error, not a KeyError."""

    def __init__(self, owner: H5Input, attrs: h5py.AttributeManager, where: str) -> None:
        self.owner, self.raw, self.where = owner, attrs, where

    def __getitem__(self, key: str):
        try:
            return self.raw[key]
        except KeyError:
            raise self.owner.missing(f"attribute '{self.where}@{key}'") from None
        except OSError as err:
            raise self.owner.corrupt(f"{self.where}@{key}", _reason(err)) from None

    def get(self, key: str, default=None):
        try:
            return self.raw.get(key, default)
        except OSError as err:
            raise self.owner.corrupt(f"{self.where}@{key}", _reason(err)) from None

    def keys(self):
        return self.raw.keys()

    def __iter__(self):
        return iter(self.raw)

    def items(self):
        return [(k, self[k]) for k in self.raw.keys()]

    def __contains__(self, key: str) -> bool:
        return key in self.raw


class CheckedDataset:
    """A dataset of an ``H5Input``: reading a corrupt chunk is the typed error."""

    def __init__(self, owner: H5Input, ds: h5py.Dataset, name: str) -> None:
        self.owner, self.ds, self.name = owner, ds, name
        self.attrs = CheckedAttrs(owner, ds.attrs, name)

    def __getitem__(self, key):
        nbytes = self._selected_bytes(key)
        if nbytes > 1 << 26:  # a large read: refused before HDF5 allocates it
            check_memory(self.owner.path, nbytes, f"dataset '{self.name}'")
        try:
            return self.ds[key]
        except OSError as err:
            raise self.owner.corrupt(self.name, _reason(err)) from None

    def _selected_bytes(self, key) -> int:
        """Bytes a read of ``key`` returns: the whole dataset, or a slice of its rows."""
        shape = self.ds.shape or ()
        first = key[0] if isinstance(key, tuple) and len(key) == 1 else key
        if isinstance(key, tuple) and not key or key is Ellipsis:
            count = math.prod(shape)
        elif isinstance(first, slice) and shape:
            count = len(range(*first.indices(shape[0]))) * math.prod(shape[1:])
        else:
            return 0
        return count * self.ds.dtype.itemsize

    def __array__(self, dtype=None, copy=None):
        a = self[()]
        return a if dtype is None else a.astype(dtype)

    def __len__(self) -> int:
        return len(self.ds)

    @property
    def shape(self) -> tuple[int, ...]:
        return self.ds.shape

    @property
    def ndim(self) -> int:
        return self.ds.ndim

    @property
    def dtype(self) -> np.dtype:
        return self.ds.dtype

    @property
    def size(self) -> int:
        return self.ds.size


def open_h5(path: str | os.PathLike, fmt: str, kind: str, made_by: str) -> H5Input:
    """Open an mgpipe HDF5 for reading, checking its ``format`` and ``format_version``
    attributes (one clear error); see ``H5Input``."""
    what = f"a {kind} HDF5 file (from '{made_by}')"
    rule = RULES.get(fmt, made_by.split()[-1])
    checked = _open_checked(path, what, kind, rule)
    try:
        found = checked.attrs.get("format")
        if found != fmt:
            raise InputError(
                path, None, f"expected {what} with format={fmt!r}", "found another kind of file"
            )
        version = checked.attrs.get("format_version", 1)
        if version != FORMAT_VERSION:
            raise InputError(
                path,
                None,
                f"expected format_version {FORMAT_VERSION} (mgpipe {__version__})",
                f"found {version}; {checked.rebuild()}",
            )
    except BaseException:
        checked.close()
        raise
    return checked


def _open_checked(path: str | os.PathLike, what: str, kind: str, rule: str) -> H5Input:
    """The file open for reading once it is a regular file HDF5 can open whose every object
    lives inside it (``check_contained``)."""
    check_regular(path, what)
    try:
        h5 = h5py.File(path, "r")
    except OSError:
        hint = f"; if mgpipe made it, rebuild it (snakemake --forcerun {rule})"
        raise InputError(
            path, None, f"expected {what}", f"found something HDF5 cannot open{hint}"
        ) from None
    checked = H5Input(h5, str(path), kind, rule)
    try:
        check_contained(checked)
    except BaseException:
        h5.close()
        raise
    return checked


def open_any_h5(path: str | os.PathLike) -> H5Input:
    """Any HDF5 file (``mgpipe info``, a source of ``metrics``), checked as ``open_h5`` checks
    one but for its format: its ``kind`` is the ``@format`` found."""
    h5 = _open_checked(path, "an HDF5 file", "HDF5", "its rule")
    fmt = h5.attrs.get("format")
    fmt = fmt.decode("utf-8", "replace") if isinstance(fmt, bytes) else str(fmt)
    h5.kind, h5.rule = fmt.removeprefix("mgpipe-"), RULES.get(fmt, "its rule")
    return h5


def check_contained(h5: H5Input) -> None:
    """Refuse what would make HDF5 read another file or more than this one holds, before any
    value is read: a link that is not a hard link (external: another file; soft: maybe a loop),
    a dataset with external raw storage (its bytes in another file: ``/etc/passwd`` as a bone
    name) or a virtual layout (mapped from other files), and a dataset declaring more data than
    is stored (chunks missing, read as fill values: a 1 MB file declaring 10**12 frames) or a
    chunk larger than the memory left."""
    links: list[tuple[str, object]] = []
    h5.h5.visititems_links(lambda name, link: links.append((name, link)))  # raising inside breaks
    for name, link in links:
        if not isinstance(link, h5py.HardLink):
            what = {h5py.ExternalLink: "an external link (to another file)"}.get(
                type(link), "a soft link"
            )
            raise h5.foreign(name, what)
        obj = h5.h5.get(name)
        if isinstance(obj, h5py.Dataset):
            _check_storage(h5, name, obj)


def _check_storage(h5: H5Input, name: str, ds: h5py.Dataset) -> None:
    plist = ds.id.get_create_plist()
    layout = plist.get_layout()
    if layout == h5py.h5d.VIRTUAL:
        raise h5.foreign(name, "a virtual dataset (mapped from other files)")
    if plist.get_external_count():
        raise h5.foreign(name, "a dataset with external storage (its bytes in another file)")
    item = ds.id.get_type().get_size()
    declared = math.prod(ds.shape or ()) * item if ds.shape is not None else 0
    if declared == 0:
        return
    if layout == h5py.h5d.CHUNKED:
        chunks = ds.chunks
        need = math.prod(-(-k // c) for k, c in zip(ds.shape, chunks))
        have = ds.id.get_num_chunks()
        check_memory(h5.path, math.prod(chunks) * item, f"each chunk of dataset '{name}'")
        if have < need:
            raise h5.oversized(name, f"{have} of its {need} chunks stored")
    elif layout == h5py.h5d.CONTIGUOUS and ds.id.get_storage_size() < declared:
        raise h5.oversized(name, f"{ds.id.get_storage_size()} of its {declared} bytes stored")


def finite_array(h5: H5Input, name: str) -> np.ndarray:
    """A numeric dataset read whole, which must hold only finite numbers."""
    a = h5[name][()]
    if a.size and not np.isfinite(a).all():
        row, *rest = np.argwhere(~np.isfinite(a))[0]
        raise InputError(
            h5.path,
            None,
            f"expected finite numbers in dataset '{name}'",
            f"found {a[(row, *rest)]} at row {row}; {h5.rebuild()}",
        )
    return a


def checked_fps(h5: H5Input) -> float:
    """The ``@fps`` of an mgpipe file, which must be finite and > 0."""
    fps = float(h5.attrs["fps"])
    if not np.isfinite(fps) or fps <= 0:
        raise InputError(
            h5.path, None, "expected @fps finite and > 0", f"found {fps:g}; {h5.rebuild()}"
        )
    return fps
