"""Vectorised fixed-point number formatting for large text motion files (AMC, BVH).

Python's ``%`` formatting costs ~0.5 µs per number, i.e. seconds for a 100,000-frame AMC
(6 million numbers). Here digits are computed with integer numpy arithmetic into a byte matrix,
padding is masked out, and the file body comes out in one boolean-indexing pass.
Numbers print like ``%.{d}f`` with trailing zeros (and a bare trailing ``.``) removed:
``-12.5``, ``0``, ``3.141593``. Rounding is ``np.rint(x·10^d)``: exact ties may round the other
way from printf, and beyond |x|·10^d ≈ 1e15 the last digit is float noise.
"""

from __future__ import annotations

import numpy as np

_SPACE, _MINUS, _DOT, _ZERO = ord(" "), ord("-"), ord("."), ord("0")


def _words(table: np.ndarray) -> np.ndarray:
    """(k, 4) bytes → (k,) uint32, so a table lookup moves four bytes at once."""
    return np.ascontiguousarray(table, dtype=np.uint8).view(np.uint32).ravel()


_DIGITS3 = np.array([list(f"{i:03d}".encode()) for i in range(1000)], dtype=np.uint8)
_PAD_D3 = _words(np.concatenate([np.zeros((1000, 1), np.uint8), _DIGITS3], axis=1))  # "?ddd"
_DOT_D3 = _words(np.concatenate([np.full((1000, 1), _DOT, np.uint8), _DIGITS3], axis=1))  # ".ddd"
_TZ3 = np.array(
    [3] + [len(s) - len(s.rstrip("0")) for s in (f"{i:03d}" for i in range(1, 1000))], dtype=np.intp
)  # trailing 0s
_KEEP_TOP = _words(
    np.stack([np.zeros(1000), np.arange(1000) >= 100, np.arange(1000) >= 10, np.ones(1000)], axis=1)
)  # leading group: no leading zeros
_KEEP_ALL3 = _words(np.array([[0, 1, 1, 1]]))[0]
# keep words of an integer group by (state, value): state 0 above the leading group (nothing),
# 1 the leading group (no leading zeros), 2 below it (all three digits)
_KEEP_GROUP = np.concatenate(
    [np.zeros(1000, np.uint32), _KEEP_TOP, np.full(1000, _KEEP_ALL3, np.uint32)]
)
_SEP_MINUS_WORD = _words(np.array([[_SPACE, _MINUS, 0, 0]]))[0]
_KEEP_SEP = _words(np.array([[1, 0, 0, 0], [1, 1, 0, 0]]))  # by sign: space, and '-' if < 0


def fixed_fields(values: np.ndarray, decimals: int) -> tuple[np.ndarray, np.ndarray]:
    """Values (n, c) → ASCII bytes (n, c, W) and a keep mask (padding False), each number
    preceded by one space.

    Each number is a row of 4-byte words — space and sign, integer digits in groups of three,
    then the fraction ('.ddd', '?ddd', …) — looked up in 1000-entry uint32 tables, and so is the
    keep mask. The sign sits in the first word wherever the number starts: masked-out padding
    vanishes when the record is joined, leaving it next to the first digit.
    """
    x = np.asarray(values, dtype=float)
    if x.ndim != 2:
        raise ValueError("expected a 2-D array of values")
    if not np.isfinite(x).all():
        raise ValueError("cannot format non-finite values")
    scale = 10**decimals
    if x.size and np.abs(x).max() * scale >= 9e18:
        raise ValueError(f"values too large for {decimals} fixed decimals")
    r = np.rint(x * scale).astype(np.int64)
    neg = r < 0
    ip, fp = np.divmod(np.abs(r), scale)
    top = int(ip.max()) if ip.size else 0
    gi = -(-len(str(top)) // 3)  # integer groups of three digits
    gf = -(-decimals // 3)  # fraction groups
    nw = 1 + gi + gf
    out = np.empty(x.shape + (nw,), dtype=np.uint32)
    keep = np.empty(out.shape, dtype=np.uint32)
    out[..., 0] = _SEP_MINUS_WORD
    keep[..., 0] = np.take(_KEEP_SEP, neg.view(np.uint8))
    nd = np.ones(ip.shape, dtype=np.intp)  # digits of the integer part ("0" has one)
    p = 10
    while p <= top:
        nd += ip >= p
        p *= 10
    lead = (nd - 1) // 3  # group holding the first digit
    q = ip
    for g in range(gi):  # right to left
        q, d = np.divmod(q, 1000)
        w = gi - g
        out[..., w] = np.take(_PAD_D3, d)
        state = 1 + np.sign(lead - g)  # 0 above the leading group, 1 at it, 2 below
        keep[..., w] = np.take(_KEEP_GROUP, state * 1000 + d)
    if gf:
        q = fp * 10 ** (3 * gf - decimals)
        tz = np.zeros(fp.shape, dtype=np.intp)  # trailing zeros of the fraction
        zero = np.ones(fp.shape, dtype=bool)
        for g in range(gf):  # right to left
            q, d = np.divmod(q, 1000)
            k = gf - 1 - g  # fraction word index, 0 holds the dot
            out[..., 1 + gi + k] = np.take(_DOT_D3 if k == 0 else _PAD_D3, d)
            tz += zero * np.take(_TZ3, d)
            zero &= d == 0
        n_frac = 3 * gf - tz  # fraction digits kept
        n = np.arange(3 * gf + 1)
        for k in range(gf):
            first = (n > 0) if k == 0 else np.zeros(n.size, bool)
            table = _words(np.stack([first, n > 3 * k, n > 3 * k + 1, n > 3 * k + 2], axis=1))
            keep[..., 1 + gi + k] = np.take(table, n_frac)
    return out.view(np.uint8).reshape(x.shape + (4 * nw,)), keep.view(np.uint8).reshape(
        x.shape + (4 * nw,)
    ).view(bool)


def format_records(
    columns: list[tuple[np.ndarray, int]],
    template: list[bytes | tuple[int, int, int]],
    chunk: int = 2048,
) -> bytes:
    """Join per-record text. ``columns`` are ``(values (n, c), decimals)`` groups with the same n;
    ``template`` items are literal bytes or ``(group, start, stop)``: that group's columns
    start…stop−1, each written as a space and the number. A run directly after a line start
    (the record's start or a literal ending in a newline) drops its first space.

    Rows go in chunks so the byte matrices stay in cache and are reused, not page-faulted anew.
    """
    n = int(columns[0][0].shape[0]) if columns else 0
    parts: list[bytes] = []
    for a in range(0, n, chunk):
        fields = [fixed_fields(np.asarray(v)[a : a + chunk], d) for v, d in columns]
        m = fields[0][0].shape[0]
        widths = [
            len(t) if isinstance(t, bytes) else fields[t[0]][0].shape[2] * (t[2] - t[1])
            for t in template
        ]
        buf = np.empty((m, int(sum(widths))), dtype=np.uint8)
        keep = np.ones(buf.shape, dtype=bool)
        at = 0
        line_start = True
        for item, w in zip(template, widths):
            if isinstance(item, bytes):
                buf[:, at : at + w] = np.frombuffer(item, dtype=np.uint8)
                line_start = item.endswith(b"\n") if item else line_start
            else:
                f, k = fields[item[0]]
                buf[:, at : at + w] = f[:, item[1] : item[2]].reshape(m, w)
                keep[:, at : at + w] = k[:, item[1] : item[2]].reshape(m, w)
                if line_start and w:
                    keep[:, at] = False
                line_start = False
            at += w
        parts.append(buf[keep].tobytes())
    return b"".join(parts)


def format_table(values: np.ndarray, decimals: int) -> bytes:
    """Rows of space-separated numbers, one line per row."""
    values = np.asarray(values, dtype=float)
    return format_records([(values, decimals)], [(0, 0, values.shape[1]), b"\n"])


def fps_text(fps: float) -> str:
    """A frame rate as the shortest decimal that reads back as exactly it (``120``, ``29.97``)."""
    return np.format_float_positional(float(fps), unique=True, trim="-")
