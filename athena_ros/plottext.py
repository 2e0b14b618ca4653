"""Text in athena's plots: user-given names are shown as written, never parsed as matplotlib math.

Scenario, probe and section names come from users and may hold ``$``
(``$x^$``, an unbalanced ``$``), which matplotlib would parse as math and
fail on at draw time.  Every plot of athena is drawn inside
:func:`literal_text` (``text.parse_math`` off) and passes names through
:func:`plot_text`.
"""

from __future__ import annotations

from typing import Any

__all__ = ["literal_text", "plot_text"]


def plot_text(text: str, limit: int = 120) -> str:
    """A user-given name as plot text: shortened to ``limit`` characters, never hidden from a legend.

    Matplotlib hides legend labels that start with ``_``; a leading space
    keeps them.  Math (``$…$``) is switched off for every plot of athena by
    :func:`literal_text`, so names with ``$`` are shown as written.
    """
    text = " ".join(str(text).split())
    if len(text) > limit:
        text = text[: limit - 1] + "…"
    return f" {text}" if text.startswith("_") else text


def literal_text() -> Any:
    """A matplotlib rc context in which no text is parsed as math: ``$x^$`` in a name is just text."""
    import matplotlib

    return matplotlib.rc_context({"text.parse_math": False})
