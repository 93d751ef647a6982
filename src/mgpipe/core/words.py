"""Counts in messages and summaries, in English: "1 clip", "2 clips" (a log reading "1 clips"
looks broken to a newcomer)."""

from __future__ import annotations


def plural(n: int, word: str, many: str | None = None) -> str:
    """``n`` and ``word``, plural unless ``n`` is 1 (``many``: an irregular plural)."""
    return f"{n} {word if n == 1 else (many or word + 's')}"
