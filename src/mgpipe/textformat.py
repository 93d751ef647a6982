"""Vectorised fixed-point number formatting for large text motion files (AMC, BVH).

Python's ``%`` formatting costs ~0.5 µs per number, i.e. seconds for a 100,000-frame AMC
(6 million numbers). Here digits are computed with integer numpy arithmetic into a byte matrix,
padding is masked out, and the file body comes out in one boolean-indexing pass.
Numbers print like ``%.{d}f`` with trailing zeros (and a bare trailing ``.``) removed:
``-12.5``, ``0``, ``3.141593``.
"""

from __future__ import annotations

import numpy as np

_SPACE, _MINUS, _DOT, _ZERO = ord(" "), ord("-"), ord("."), ord("0")


_LUT3 = np.array([list(f"{i:03d}".encode()) for i in range(1000)], dtype=np.uint8)   # "000".."999"
_TZ3 = np.array([3] + [len(s) - len(s.rstrip("0")) for s in (f"{i:03d}" for i in range(1, 1000))],
                dtype=np.int8)                                                      # trailing zeros


def fixed_fields(values: np.ndarray, decimals: int) -> tuple[np.ndarray, np.ndarray]:
    """Values (n, c) → ASCII bytes (n, c, W) and a keep mask (padding False), right-aligned.

    Digits are produced three at a time through a 1000-entry lookup table.
    """
    x = np.asarray(values, dtype=float)
    if x.ndim != 2:
        raise ValueError("expected a 2-D array of values")
    if not np.isfinite(x).all():
        raise ValueError("cannot format non-finite values")
    scale = 10 ** decimals
    if x.size and np.abs(x).max() * scale >= 9e18:
        raise ValueError(f"values too large for {decimals} fixed decimals")
    r = np.rint(x * scale).astype(np.int64)
    neg = r < 0
    ip, fp = np.divmod(np.abs(r), scale)
    top = int(ip.max()) if ip.size else 0
    n_int = len(str(top))
    gi = -(-n_int // 3)                       # integer groups of three digits
    gf = -(-decimals // 3)                    # fraction groups
    wi = 1 + 3 * gi                           # sign column + integer digits
    width = wi + (1 + 3 * gf if decimals else 0)
    out = np.empty(x.shape + (width,), dtype=np.uint8)
    q = ip
    for g in range(gi):                       # right to left
        q, d = np.divmod(q, 1000)
        out[..., wi - 3 * (g + 1):wi - 3 * g] = _LUT3[d]
    nd = np.ones(ip.shape, dtype=np.int64)    # digits of the integer part
    p = 10
    while p <= top:
        nd += ip >= p
        p *= 10
    col = np.arange(width)
    first = wi - nd                           # first integer digit
    keep = (col >= first[..., None]) & (col < wi)
    sign = (col == (first - 1)[..., None]) & neg[..., None]
    out[..., 0] = _SPACE
    out[sign] = _MINUS
    keep |= sign
    if decimals:
        out[..., wi] = _DOT
        q = fp * 10 ** (3 * gf - decimals)
        tz = np.zeros(fp.shape, dtype=np.int64)
        zero_so_far = np.ones(fp.shape, dtype=bool)
        for g in range(gf):                   # right to left
            q, d = np.divmod(q, 1000)
            out[..., width - 3 * (g + 1):width - 3 * g] = _LUT3[d]
            tz += np.where(zero_so_far, _TZ3[d], 0)
            zero_so_far &= d == 0
        n_frac = 3 * gf - tz                  # fraction digits kept
        keep |= (col > wi) & (col <= (wi + n_frac)[..., None])
        keep[..., wi] = n_frac > 0
    return out, keep


def format_records(columns: list[tuple[np.ndarray, int]], template: list[bytes | tuple[int, int]],
                   chunk: int = 2048) -> bytes:
    """Join per-record text. ``columns`` are ``(values (n, c), decimals)`` groups with the same n;
    ``template`` items are literal bytes or ``(group, column)`` references into them.

    Rows go in chunks so the byte matrices stay in cache and are reused, not page-faulted anew.
    """
    n = int(columns[0][0].shape[0]) if columns else 0
    parts: list[bytes] = []
    for a in range(0, n, chunk):
        fields = [fixed_fields(np.asarray(v)[a:a + chunk], d) for v, d in columns]
        m = fields[0][0].shape[0]
        widths = [len(t) if isinstance(t, bytes) else fields[t[0]][0].shape[2] for t in template]
        buf = np.empty((m, int(sum(widths))), dtype=np.uint8)
        keep = np.ones(buf.shape, dtype=bool)
        at = 0
        for item, w in zip(template, widths):
            if isinstance(item, bytes):
                buf[:, at:at + w] = np.frombuffer(item, dtype=np.uint8)
            else:
                f, k = fields[item[0]]
                buf[:, at:at + w] = f[:, item[1]]
                keep[:, at:at + w] = k[:, item[1]]
            at += w
        parts.append(buf[keep].tobytes())
    return b"".join(parts)


def format_table(values: np.ndarray, decimals: int, sep: bytes = b" ", end: bytes = b"\n") -> bytes:
    """Rows of numbers separated by ``sep``, each row ending with ``end``."""
    values = np.asarray(values, dtype=float)
    c = values.shape[1]
    template: list[bytes | tuple[int, int]] = []
    for k in range(c):
        template += [(0, k), sep if k < c - 1 else end]
    return format_records([(values, decimals)], template)
