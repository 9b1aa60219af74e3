"""How scene problems are told: :class:`SceneError` (every problem, one per line) and the pieces
of its messages (values as TOML, type names, the closest valid spelling)."""

from __future__ import annotations

import difflib
import numbers
from collections.abc import Iterable, Mapping
from typing import Any

from ancf_core.scene.toml import toml_value


class SceneError(ValueError):
    """A scene that cannot be simulated; ``str()`` lists every problem, one per line.

    ``problems`` holds one message per problem, each naming the key and the value; ``source``
    (optional) says where the scene came from, e.g. the file name.
    """

    def __init__(self, problems: Iterable[str], source: str | None = None) -> None:
        problems = list(problems)
        super().__init__(problems, source)
        self.problems = problems
        self.source = source

    SHOWN = 20
    """Problems printed at most; a 2 M-entry array once printed 2 M lines."""

    def __str__(self) -> str:
        head = [f"{self.source}:"] if self.source else []
        lines = [f"  - {p if len(p) <= 300 else p[:300] + ' ...'}"
                 for p in self.problems[:self.SHOWN]]
        if len(self.problems) > self.SHOWN:
            lines.append(f"  ... and {len(self.problems) - self.SHOWN} more problems")
        return "\n".join(head + lines)


def show_value(value: Any) -> str:
    """A value as messages show it: TOML, strings in single quotes (``'tip'``, ``13``)."""
    return toml_value(value, literal=True)


def type_phrase(value: Any) -> str:
    """Name the TOML type of a value with its article (``'a string'``, ``'an integer'``)."""
    if type(value).__name__ in ("bool_", "bool"):  # numpy's, not a subclass of bool
        return "a boolean"
    for kind, phrase in ((bool, "a boolean"), (numbers.Integral, "an integer"),
                         (numbers.Real, "a float"),
                         (str, "a string"), (Mapping, "a table"), ((list, tuple), "an array")):
        if isinstance(value, kind):
            return phrase
    return f"a {type(value).__name__}"


def closest(word: Any, choices: Iterable[str]) -> str | None:
    """The choice closest to ``word`` (case-insensitive, :func:`difflib.get_close_matches`)."""
    if not isinstance(word, str):
        return None
    by_lower = {c.lower(): c for c in choices}
    close = difflib.get_close_matches(word.lower(), list(by_lower), n=1, cutoff=0.6)
    return by_lower[close[0]] if close else None


def suggestion(word: Any, choices: Iterable[str], prefix: str = "") -> str:
    """``"; did you mean '<prefix>x'?"`` for the closest choice, or ``""`` when none is close."""
    match = closest(word, choices)
    return f"; did you mean '{prefix}{match}'?" if match else ""
