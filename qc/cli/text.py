"""Text from files and the database, made safe for a terminal."""

from __future__ import annotations

import re

CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u061c\u180e\u200b-\u200f\u202a-\u202e"
                     "\u2060-\u2064\u2066-\u2069\ufeff]")
"""Terminal control characters (ESC, BEL, CSI, ...), tab and newline excepted, and the
bidirectional controls and zero-width characters that make a text print as another."""


def clean(text: str) -> str:
    """``text`` without terminal control or invisible characters (each becomes U+FFFD)."""
    return CONTROL.sub("\ufffd", text)
