"""The AMC parsers accept one language (issue 11), and no mutated file crashes a parser.

- A property test (hypothesis, derandomized): the column-wise fast path and the careful
  line-by-line parser, fed the same mutated AMC, give the same motion or the same error (same
  file, same line, same message).
- A bounded fuzz test: seeded mutations of the fixture and embedded ASF/AMC files through both
  AMC parsers and the ASF parser; anything but an ``InputError`` naming the file (and a line
  inside it) is a failure. Bounded by a case count and a 20 s budget.
"""

from __future__ import annotations

import random
import re
import time
from pathlib import Path

import numpy as np
import pytest
from hostile import FIXTURES, TOKENS, mutate, walk_amc
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mgpipe.core.errors import InputError
from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf, parse_asf_text

WALK = Path(__file__).resolve().parents[1] / "data" / "walk"
TINY = parse_asf(FIXTURES / "tiny.asf")
BASES = [(FIXTURES / "tiny.amc").read_text(), walk_amc(12, 0.3, 0.1)]
# what the mutations put in: the fuzz tokens, and numbers written every way a language might
# take or refuse them
VOCAB = TOKENS + [
    "12",
    "-3.5",
    "+.5",
    "1.",
    ".5e-3",
    "1E+2",
    "١٢",
    "१",
    "1٢",
    "۳",
    "1_0",
    "0_1",
    "٣.٥",
    "1e1_0",
    "Infinity",
    "NaN",
    "-0.0",
    "00012",
    "0x1p3",
    "1e",
    "e1",
    "1..2",
    "--5",
    "2147483648",
    "9223372036854775807",
    "٫",
]


def outcome(path: Path, careful: bool):
    try:
        m = parse_amc(path, TINY, careful=careful)
    except InputError as e:
        return ("error", e.file, e.line, str(e))
    return ("ok", m.channels.tobytes(), m.frame_numbers.tobytes(), tuple(m.bone_order))


@st.composite
def mutated_amc(draw) -> str:
    lines = draw(st.sampled_from(BASES)).split("\n")
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1))
        toks = lines[i].split(" ")
        k = draw(st.integers(0, len(toks) - 1))
        op = draw(st.integers(0, 3))
        tok = draw(st.sampled_from(VOCAB))
        if op == 0:
            toks[k] = tok
        elif op == 1:
            toks.insert(k, tok)
        elif op == 2:
            toks[k] = toks[k][: len(toks[k]) // 2] + tok + toks[k][len(toks[k]) // 2 :]
        else:
            lines[i] = tok
            continue
        lines[i] = " ".join(toks)
    return "\n".join(lines)


@settings(
    derandomize=True,
    max_examples=400,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(text=mutated_amc())
def test_fast_and_careful_parsers_accept_the_same_language(tmp_path_factory, text: str) -> None:
    p = tmp_path_factory.mktemp("amc") / "m.amc"
    p.write_text(text, encoding="utf-8", errors="surrogatepass")
    fast, careful = outcome(p, False), outcome(p, True)
    assert fast == careful


def test_the_parsers_agree_on_valid_files_with_signs_and_exponents(tmp_path: Path) -> None:
    text = re.sub(
        r"^(thigh|root) (\S+)",
        lambda m: f"{m[1]} {float(m[2]):+.6e}",
        walk_amc(200, 0.1, 0.2),
        flags=re.M,
    )
    p = tmp_path / "m.amc"
    p.write_text(text)
    fast, careful = parse_amc(p, TINY), parse_amc(p, TINY, careful=True)
    assert np.array_equal(fast.channels, careful.channels)
    assert fast.channels[0, 0] == float(text.split("root ")[1].split()[0])


FUZZ_CASES = 4000
FUZZ_SECONDS = 20.0


def fuzz_inputs() -> list[tuple[str, str, object]]:
    """(kind, text, skeleton) seeds: the tiny fixture and the embedded walk dataset."""
    out: list[tuple[str, str, object]] = [
        ("asf", (FIXTURES / "tiny.asf").read_text(), None),
        ("amc", (FIXTURES / "tiny.amc").read_text(), TINY),
        ("amc", BASES[1], TINY),
    ]
    if (WALK / "16.asf").exists():
        skel = parse_asf(WALK / "16.asf")
        body = (WALK / "16_11.amc").read_text().split("\n")
        stride = len(skel.amc_bones) + 1
        k = next(i for i, ln in enumerate(body) if ln.strip().isdigit())
        out.append(("asf", (WALK / "16.asf").read_text(), None))
        out.append(("amc", "\n".join(body[: k + 8 * stride]) + "\n", skel))
    return out


@pytest.mark.slow
def test_bounded_fuzz_never_crashes_a_parser(tmp_path: Path) -> None:
    rng = random.Random(20261215)
    seeds = fuzz_inputs()
    p = tmp_path / "f.amc"
    crashes: list[str] = []
    t0 = time.perf_counter()
    done = 0
    while done < FUZZ_CASES and time.perf_counter() - t0 < FUZZ_SECONDS:
        kind, base, skel = seeds[done % len(seeds)]
        text = mutate(base, rng)
        n_lines = text.count("\n") + 1
        done += 1
        try:
            if kind == "asf":
                parse_asf_text(text, "f.asf")
                continue
            p.write_text(text, encoding="utf-8", errors="surrogatepass")
            results = []
            for careful in (False, True):
                try:
                    m = parse_amc(p, skel, careful=careful)
                    results.append(("ok", m.channels.tobytes(), m.frame_numbers.tobytes()))
                except InputError as e:
                    results.append(("error", e.line, str(e)))
                    assert e.file == str(p)
                    assert e.line is None or 1 <= e.line <= n_lines + 1, (e.line, n_lines)
            assert results[0] == results[1], results
        except InputError as e:
            assert e.file == "f.asf" and (e.line is None or 1 <= e.line <= n_lines + 1)
        except Exception as e:  # noqa: BLE001 (a crash is what this test counts)
            crashes.append(f"{kind}: {type(e).__name__}: {e}")
    assert done >= min(FUZZ_CASES, 500), f"only {done} cases in {FUZZ_SECONDS} s"
    assert not crashes, crashes[:5]


@pytest.mark.parametrize(
    "token", ["99999999999999999999", "\u00b2", "\u0663", "1_0", "1_000", "\uff15", "1e400"]
)
def test_each_fuzz_crash_of_the_audit_is_now_a_typed_error(tmp_path: Path, token: str) -> None:
    """The tokens behind the audit's crashes and silent readings, as frame numbers and values
    (a 20-digit value is a fine number; as a frame number it is beyond int64)."""
    base = (FIXTURES / "tiny.amc").read_text()
    texts = [base.replace("\n2\n", f"\n{token}\n")]
    if not token.isdigit():
        texts.append(base.replace("shin 40 5", f"shin 40 {token}"))
    for text in texts:
        p = tmp_path / "m.amc"
        p.write_text(text)
        for careful in (False, True):
            with pytest.raises(InputError) as e:
                parse_amc(p, TINY, careful=careful)
            assert e.value.file == str(p) and e.value.line in (7, 8), str(e.value)
