"""The error raised for a scene that cannot be run, and the key-checking helper."""

from __future__ import annotations

import difflib
import itertools
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

__all__ = ["SceneError", "SceneWarning", "Table", "Terminated"]


class SceneError(ValueError):
    """A scene file (or a scene built in Python) that cannot be run.

    The message names the file, the key, the value found and what was expected,
    for example ``scene.toml: [release] thickness = -1.0: expected a number > 0 (m)``.

    Attributes
    ----------
    key : str or None
        Dotted key (``"release.thickness"``), or ``None`` for file-level problems.
    value : object
        The offending value (``None`` when the key is missing).
    source : str
        The scene file (or ``"<scene>"`` for a scene built in Python).
    """

    def __init__(
        self, message: str, *, key: str | None = None, value: Any = None, source: str = "<scene>"
    ):
        super().__init__(f"{source}: {message}")
        self.key = key
        self.value = value
        self.source = source


class Terminated(KeyboardInterrupt):
    """A run stopped by SIGTERM, handled like Ctrl-C (SIGINT).

    Raised by :func:`runout.run` (and ``runout run``) when the process receives SIGTERM
    during a run and no other SIGTERM handler was installed: the result file is closed
    with ``status = "interrupted: ..."`` and keeps every snapshot written so far. A
    subclass of :class:`KeyboardInterrupt`, so ``except KeyboardInterrupt`` catches both.
    """


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _section_key(key: str) -> str:
    section, _, rest = key.partition(".")
    return f"[{section}] {rest}" if rest else f"[{section}]"


class Table:
    """One TOML table being validated: typed getters, and unknown keys as errors.

    Parameters
    ----------
    data : mapping
        The raw table.
    name : str
        Dotted name of the table (``"release"``, ``"release.inflow[0]"``).
    source : str
        The scene file, for messages.
    base_dir : Path
        Directory that relative paths are relative to.
    """

    def __init__(self, data: Any, name: str, source: str, base_dir: Path):
        self.name = name
        self.source = source
        self.base_dir = base_dir
        if not isinstance(data, Mapping):
            raise SceneError(
                f"[{name}] = {_show(data)}: expected a table", key=name, value=data, source=source
            )
        self.data = dict(data)
        self._used: set[str] = set()

    # -- messages ---------------------------------------------------------------------
    def dotted(self, key: str) -> str:
        """The dotted key ``table.key``."""
        return f"{self.name}.{key}"

    def error(self, key: str, expected: str, value: Any = None) -> SceneError:
        """A :class:`SceneError` for ``key`` with the value found and what was expected."""
        if key not in self.data:
            return SceneError(
                f"{_section_key(self.dotted(key))} is missing: expected {expected}",
                key=self.dotted(key),
                source=self.source,
            )
        value = self.data[key] if value is None else value
        return SceneError(
            f"{_section_key(self.dotted(key))} = {_show(value)}: expected {expected}",
            key=self.dotted(key),
            value=value,
            source=self.source,
        )

    def fail(self, message: str, key: str | None = None) -> SceneError:
        """A :class:`SceneError` with a free message about this table (or one of its keys)."""
        where = _section_key(self.dotted(key)) if key else f"[{self.name}]"
        return SceneError(
            f"{where}: {message}",
            key=self.dotted(key) if key else self.name,
            value=self.data.get(key) if key else None,
            source=self.source,
        )

    # -- access -----------------------------------------------------------------------
    def has(self, key: str) -> bool:
        """Whether ``key`` is present."""
        return key in self.data

    def raw(self, key: str, default: Any = None) -> Any:
        """The raw value of ``key`` (marked as used)."""
        self._used.add(key)
        return self.data.get(key, default)

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        required: bool = False,
        minimum: float | None = None,
        maximum: float | None = None,
        exclusive_minimum: bool = False,
        exclusive_maximum: bool = False,
        unit: str = "",
    ) -> float | None:
        """A finite number, optionally bounded."""
        self._used.add(key)
        if key not in self.data:
            if required:
                raise self.error(
                    key,
                    self._describe_number(
                        minimum, maximum, exclusive_minimum, exclusive_maximum, unit
                    ),
                )
            return default
        value = self.data[key]
        expected = self._describe_number(
            minimum, maximum, exclusive_minimum, exclusive_maximum, unit
        )
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, expected)
        value = float(value)
        if not math.isfinite(value):
            raise self.error(key, expected)
        if minimum is not None and (value < minimum or (exclusive_minimum and value == minimum)):
            raise self.error(key, expected)
        if maximum is not None and (value > maximum or (exclusive_maximum and value == maximum)):
            raise self.error(key, expected)
        return value

    @staticmethod
    def _describe_number(minimum, maximum, exclusive_minimum, exclusive_maximum, unit) -> str:
        parts = []
        if minimum is not None:
            parts.append(f"{'>' if exclusive_minimum else '>='} {minimum:g}")
        if maximum is not None:
            parts.append(f"{'<' if exclusive_maximum else '<='} {maximum:g}")
        text = "a number" + (" " + " and ".join(parts) if parts else "")
        return f"{text} ({unit})" if unit else text

    def integer(
        self, key: str, default: int, *, minimum: int | None = None, choices: Iterable[int] = ()
    ) -> int:
        """An integer, optionally bounded or from a set of choices."""
        self._used.add(key)
        if key not in self.data:
            return default
        value = self.data[key]
        choices = tuple(choices)
        expected = (
            f"one of {', '.join(map(str, choices))}"
            if choices
            else "an integer" + (f" >= {minimum}" if minimum is not None else "")
        )
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, expected)
        if (minimum is not None and value < minimum) or (choices and value not in choices):
            raise self.error(key, expected)
        return value

    def boolean(self, key: str, default: bool) -> bool:
        """A boolean (``true``/``false``)."""
        self._used.add(key)
        if key not in self.data:
            return default
        value = self.data[key]
        if not isinstance(value, bool):
            raise self.error(key, "true or false")
        return value

    def string(
        self,
        key: str,
        default: str | None = None,
        *,
        required: bool = False,
        choices: Iterable[str] = (),
    ) -> str | None:
        """A string, optionally from a set of choices."""
        self._used.add(key)
        choices = tuple(choices)
        expected = f"one of {', '.join(repr(c) for c in choices)}" if choices else "a string"
        if key not in self.data:
            if required:
                raise self.error(key, expected)
            return default
        value = self.data[key]
        if not isinstance(value, str) or (choices and value not in choices):
            raise self.error(key, expected)
        return value

    def path(self, key: str, *, must_exist: bool = True, what: str = "file") -> Path | None:
        """A path relative to the scene file; checked to exist unless told otherwise."""
        self._used.add(key)
        if key not in self.data:
            return None
        value = self.data[key]
        if not isinstance(value, str) or not value:
            raise self.error(key, f"the path of a {what} (a string)")
        path = Path(value).expanduser()
        if not path.is_absolute():
            path = self.base_dir / path
        if must_exist and not path.is_file():
            raise self.fail(f"{what} not found: {path}", key)
        return path

    def numbers(
        self,
        key: str,
        *,
        min_length: int = 1,
        increasing: bool = False,
        minimum: float | None = None,
        unit: str = "",
    ) -> tuple[float, ...] | None:
        """A list of finite numbers."""
        self._used.add(key)
        if key not in self.data:
            return None
        value = self.data[key]
        what = f"a list of at least {min_length} numbers"
        if increasing:
            what += ", strictly increasing"
        if minimum is not None:
            what += f", each >= {minimum:g}"
        if unit:
            what += f" ({unit})"
        if not isinstance(value, list) or len(value) < min_length:
            raise self.error(key, what)
        out = []
        for v in value:
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise self.error(key, what)
            if minimum is not None and v < minimum:
                raise self.error(key, what)
            out.append(float(v))
        if increasing and any(b <= a for a, b in itertools.pairwise(out)):
            raise self.error(key, what)
        return tuple(out)

    def point(self, key: str) -> tuple[float, float] | None:
        """A point ``[x, y]`` in map coordinates."""
        self._used.add(key)
        if key not in self.data:
            return None
        value = self.data[key]
        if not _is_point(value):
            raise self.error(key, "a point [x, y] of two numbers (map coordinates, m)")
        return (float(value[0]), float(value[1]))

    def table(self, key: str, *, required: bool = False) -> Table | None:
        """A sub-table."""
        self._used.add(key)
        if key not in self.data:
            if required:
                raise self.error(key, "a table")
            return None
        return Table(self.data[key], self.dotted(key), self.source, self.base_dir)

    def check_keys(self, known: Iterable[str]) -> None:
        """Raise for an unknown key now, before checks that a typo would confuse."""
        known = set(known)
        for key in self.data:
            if key not in known:
                self._unknown(key, known)

    def _unknown(self, key: str, known: set[str]) -> None:
        close = difflib.get_close_matches(key, sorted(known), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        valid = ", ".join(sorted(known)) or "none"
        raise SceneError(
            f"{_section_key(self.dotted(key))}: unknown key{hint}; "
            f"the keys of [{self.name}] are: {valid}",
            key=self.dotted(key),
            value=self.data[key],
            source=self.source,
        )

    def finish(self, extra: Iterable[str] = ()) -> None:
        """Raise for any key that no getter asked for (a typo, or a key of another section)."""
        known = self._used | set(extra)
        for key in self.data:
            if key not in known:
                self._unknown(key, known)


def _is_number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)


def _is_point(v: Any) -> bool:
    return isinstance(v, list | tuple) and len(v) == 2 and all(_is_number(c) for c in v)


class SceneWarning(UserWarning):
    """Something about a scene worth telling the user that does not stop the run."""
