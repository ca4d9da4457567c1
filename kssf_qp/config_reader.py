"""Typed readers for configuration values (what YAML gives) that name the key path.

The one place for the generic pieces of every schema of the package (task files, robot
files, controller parameters, danger sources):

- key paths: :func:`join` (``a.b``, ``a[0]``);
- re-anchoring an error raised below a key path: :func:`rewrap` (under a key path),
  :func:`in_file` (behind a file name);
- :class:`Reader`: mappings with known keys (``mapping``, ``check_keys``), typed values with
  range checks (``number``, ``integer``, ``boolean``, ``string``, ``choice``, ``vector``) and
  their ``get_*`` forms that read ``cfg[key]`` with an optional default;
- :func:`array`: a finite float array of a given shape.

Every reader raises :class:`~kssf_qp.errors.ConfigError` whose ``path`` is the full key path
and whose message says what is allowed: ``tasks/exp1.yaml: field.gamma: must be > 0, got -1``.
A :class:`Reader` holds the message texts of one schema (the schemas' texts differ in small
ways that their tests pin); the module-level ``get_float`` ... are the default reader's,
which the task-file schema uses. An unknown key reads the same in every schema
(:data:`UNKNOWN_KEY`): ``unknown key; allowed: a, b, c`` in the schema's order, with a
close match offered first (``unknown key; did you mean 'gamma'? allowed: ...``).

Layering: this module needs numpy and :mod:`kssf_qp.errors` only, so every layer may import it.
"""

from __future__ import annotations

import difflib
import math
import operator
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from kssf_qp.errors import ConfigError

_MISSING = object()
_REAL = (int, float, np.integer, np.floating)
_OPS = (">", ">=", "<", "<=")
_HOLDS = {">": operator.gt, ">=": operator.ge, "<": operator.lt, "<=": operator.le}
#: The one wording of an unknown key, in every schema (fields ``hint``, ``allowed``).
UNKNOWN_KEY = "unknown key; {hint}allowed: {allowed}"


def comma_names(text: str | None) -> list[str] | None:
    """The names of a comma-separated command-line value (``"none, pinv,hqp"``), blanks
    dropped; None for None or an empty value."""
    names = [n.strip() for n in (text or "").split(",") if n.strip()]
    return names or None


def unknown_key(key: Any, allowed: Iterable[str]) -> str:
    """The message of an unknown ``key`` among ``allowed`` (:data:`UNKNOWN_KEY`): the allowed
    keys in the schema's order, with the closest one suggested when there is one."""
    allowed = tuple(allowed)
    close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.75)
    hint = f"did you mean {close[0]!r}? " if close else ""
    return UNKNOWN_KEY.format(hint=hint, allowed=", ".join(allowed))


def join(path: str, key: str | int) -> str:
    """The dotted path of ``key`` below ``path``: ``join("a", "b") == "a.b"``, list items as
    ``join("a", 0) == "a[0]"``, ``join("", "b") == "b"``."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def rewrap(exc: ConfigError, prefix: str, rename: Mapping[str, str] | None = None) -> ConfigError:
    """``exc`` re-anchored under the key path ``prefix`` (same message).

    For errors raised by a constructor (path = its parameter name) or by a nested
    ``from_config`` (path relative to its mapping); ``rename`` maps the first path component
    to its YAML key (``{"T_wl": "pose"}``).
    """
    head, sep, tail = exc.path.partition(".")
    head = (rename or {}).get(head, head)
    return ConfigError(join(prefix, head + sep + tail), exc.message)


def in_file(exc: ConfigError, source: str) -> ConfigError:
    """``exc`` with the file name in front of its key path: ``source: key.path: message``
    (``source: message`` when the error has no key path; unchanged when ``source`` is empty)."""
    if not source:
        return ConfigError(exc.path, exc.message)
    return ConfigError(f"{source}: {exc.path}" if exc.path else source, exc.message)


def is_real(x: Any) -> bool:
    """True for a real number: Python or numpy int/float, not a bool."""
    return isinstance(x, _REAL) and not isinstance(x, bool)


def array(x: Any, shape: tuple[int | None, ...], path: str) -> np.ndarray:
    """A finite float array of the given shape (``None`` = any length along that axis)."""
    try:
        a = np.array(x, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(path, f"must be numeric with shape {_fmt(shape)}, got {x!r}") from None
    dims = zip(shape, a.shape, strict=False)
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in dims):
        raise ConfigError(path, f"must have shape {_fmt(shape)}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ConfigError(path, f"must be finite, got {a.tolist()}")
    return a


def _fmt(shape: tuple[int | None, ...]) -> str:
    inner = ", ".join("N" if s is None else str(s) for s in shape)
    return f"({inner},)" if len(shape) == 1 else f"({inner})"


@dataclass(frozen=True)
class Reader:
    """The readers of one schema, with its message texts.

    Templates are :meth:`str.format` strings with the fields ``raw`` (the value as given),
    ``value`` (it as a float), ``type`` (its type name), ``allowed`` (the allowed keys or
    choices, joined by ``", "``, in the schema's order), ``length``, ``unit`` and ``ge``. The
    defaults are the task file's texts. Unknown keys are :func:`unknown_key`'s (one wording).
    """

    #: a value that is not a mapping (fields ``type``, ``raw``; in check_keys ``allowed``)
    not_mapping: str = "must be a mapping, got {type}"
    #: how errors about the document itself (empty key path) name it
    top: str = ""
    #: reject mapping keys that are not strings ("keys must be strings, got 1")
    string_keys: bool = False
    #: a required key that is absent
    missing_key: str = "is required"
    #: a value that is not a real number (fields ``raw``, ``type``)
    not_number: str = "must be a number, got {raw!r}"
    #: how a number is shown after "must be finite, got" / "must be > 0, got"
    shown: str = "{value:g}"
    #: with a lower and an upper bound, one message "must be in (lo, hi]"
    intervals: bool = False
    #: a value that is not an integer (fields ``raw``, ``ge``)
    not_integer: str = "must be an integer, got {raw!r}"
    #: an integer below its lower bound (fields ``raw``, ``ge``)
    integer_low: str = "must be >= {ge}, got {raw}"
    #: an integer above its upper bound (fields ``raw``, ``le``)
    integer_high: str = "must be <= {le}, got {raw}"
    #: a value not among the choices (fields ``allowed``, ``raw``)
    choice_error: str = "must be one of {allowed}; got {raw!r}"
    #: a value that is not a list of ``length`` numbers (fields ``length``, ``unit``, ``raw``)
    not_vector: str = "must be a list of {length} numbers{unit}, got {raw!r}"
    #: a bad vector entry; None: the entry is read by :meth:`number` (its messages)
    bad_entry: str | None = "must be a finite number, got {raw!r}"

    # ---------------------------------------------------------------- mappings
    def mapping(self, raw: Any, path: str) -> Mapping[str, Any]:
        """``raw`` if it is a mapping (with string keys if :attr:`string_keys`)."""
        if not isinstance(raw, Mapping):
            raise ConfigError(path or self.top, self.not_mapping.format(
                type=type(raw).__name__, raw=raw, allowed=""))
        if self.string_keys:
            for key in raw:
                self._string_key(key, path)
        return raw

    def check_keys(
        self, cfg: Any, path: str, allowed: Iterable[str], required: Iterable[str] = (),
        unlisted: Iterable[str] = (),
    ) -> Mapping[str, Any]:
        """``cfg`` if it is a mapping with only ``allowed`` keys (the first other key in the
        mapping's order is the error, which lists the allowed ones) and every ``required``.
        ``unlisted`` keys are accepted too but neither listed nor suggested: keys a caller
        fills in that a file may not write (a controller's ``period_s``, the task's)."""
        allowed = tuple(allowed)
        accepted = (*allowed, *unlisted)
        listed = ", ".join(allowed)
        if not isinstance(cfg, Mapping):
            raise ConfigError(path or self.top, self.not_mapping.format(
                type=type(cfg).__name__, raw=cfg, allowed=listed))
        for key in cfg:
            if self.string_keys:
                self._string_key(key, path)
            if key not in accepted:
                raise ConfigError(join(path, str(key)), unknown_key(key, allowed))
        for key in required:
            if key not in cfg:
                raise ConfigError(join(path, key), self.missing_key)
        return cfg

    def _string_key(self, key: Any, path: str) -> None:
        if not isinstance(key, str):
            raise ConfigError(path or self.top, f"keys must be strings, got {key!r}")

    # ---------------------------------------------------------------- values
    def number(
        self,
        raw: Any,
        path: str,
        *,
        gt: float | None = None,
        ge: float | None = None,
        lt: float | None = None,
        le: float | None = None,
    ) -> float:
        """A finite real number (Python or numpy, not a bool) as a float, optionally bounded:
        ``gt < x``, ``ge <= x``, ``x < lt``, ``x <= le``."""
        if not is_real(raw):
            raise ConfigError(path, self.not_number.format(raw=raw, type=type(raw).__name__))
        value = float(raw)
        shown = self.shown
        if not math.isfinite(value):
            raise ConfigError(path, f"must be finite, got {shown.format(raw=raw, value=value)}")
        bounds = [(op, b) for op, b in zip(_OPS, (gt, ge, lt, le), strict=True) if b is not None]
        broken = [(op, b) for op, b in bounds if not _HOLDS[op](value, b)]
        if not broken:
            return value
        shown = shown.format(raw=raw, value=value)
        lows = [(op, b) for op, b in bounds if op[0] == ">"]
        highs = [(op, b) for op, b in bounds if op[0] == "<"]
        if self.intervals and lows and highs:
            (lo_op, lo), (hi_op, hi) = lows[0], highs[0]
            lo_s = f"({lo:g}" if lo_op == ">" else f"[{lo:g}"
            hi_s = f"{hi:g})" if hi_op == "<" else f"{hi:g}]"
            raise ConfigError(path, f"must be in {lo_s}, {hi_s}, got {shown}")
        op, b = broken[0]
        raise ConfigError(path, f"must be {op} {b:g}, got {shown}")

    def integer(self, raw: Any, path: str, *, ge: int | None = None,
                le: int | None = None) -> int:
        """An integer (Python or numpy, not a bool), optionally ``>= ge`` and ``<= le``."""
        if isinstance(raw, bool) or not isinstance(raw, int | np.integer):
            raise ConfigError(path, self.not_integer.format(raw=raw, ge=ge))
        if ge is not None and raw < ge:
            raise ConfigError(path, self.integer_low.format(raw=raw, ge=ge))
        if le is not None and raw > le:
            raise ConfigError(path, self.integer_high.format(raw=raw, le=le))
        return int(raw)

    def boolean(self, raw: Any, path: str) -> bool:
        """A true boolean (Python or numpy; not 0/1, not a string)."""
        if not isinstance(raw, bool | np.bool_):
            raise ConfigError(path, f"must be true or false, got {raw!r}")
        return bool(raw)

    def string(self, raw: Any, path: str, *, empty: bool = False,
               choices: Iterable[str] | None = None) -> str:
        """A string (non-empty unless ``empty``), optionally one of ``choices``."""
        if not isinstance(raw, str) or not (raw or empty):
            kind = "a string" if empty else "a non-empty string"
            raise ConfigError(path, f"must be {kind}, got {raw!r}")
        return raw if choices is None else self.choice(raw, path, choices)

    def choice(self, raw: Any, path: str, allowed: Iterable[str]) -> Any:
        """``raw`` if it is one of ``allowed`` (no type check: anything else is not allowed)."""
        allowed = tuple(allowed)
        if raw not in allowed:
            raise ConfigError(path, self.choice_error.format(allowed=", ".join(allowed), raw=raw))
        return raw

    def vector(self, raw: Any, path: str, length: int, *, unit: str = "") -> np.ndarray:
        """A list (or tuple) of ``length`` finite numbers as a float array; ``unit`` is named
        in the message (``must be a list of 3 numbers [m]``)."""
        if not isinstance(raw, list | tuple) or len(raw) != length:
            raise ConfigError(path, self.not_vector.format(
                length=length, unit=f" [{unit}]" if unit else "", raw=raw))
        if self.bad_entry is None:
            return np.array([self.number(x, join(path, i)) for i, x in enumerate(raw)])
        for i, x in enumerate(raw):
            if not is_real(x) or not math.isfinite(x):
                raise ConfigError(join(path, i), self.bad_entry.format(raw=x))
        return np.asarray(raw, dtype=float)

    # ---------------------------------------------------------------- cfg[key] readers
    def _lookup(self, cfg: Mapping[str, Any], key: str, path: str, default: Any):
        """``(key path, value, found)``: the value at ``key``, or ``default`` (found False);
        a missing key without a default is a ConfigError."""
        p = join(path, key)
        if key in cfg:
            return p, cfg[key], True
        if default is _MISSING:
            raise ConfigError(p, self.missing_key)
        return p, default, False

    def get_float(self, cfg: Mapping[str, Any], key: str, path: str, default: Any = _MISSING,
                  **bounds: float | None) -> float:
        """``number(cfg[key])`` with ``bounds`` (gt, ge, lt, le); ``default`` if absent
        (returned as given, unchecked)."""
        p, value, found = self._lookup(cfg, key, path, default)
        return self.number(value, p, **bounds) if found else value

    def get_int(self, cfg: Mapping[str, Any], key: str, path: str, default: Any = _MISSING,
                *, ge: int | None = None, le: int | None = None) -> int:
        """``integer(cfg[key], ge=ge, le=le)``; ``default`` if absent."""
        p, value, found = self._lookup(cfg, key, path, default)
        return self.integer(value, p, ge=ge, le=le) if found else value

    def get_bool(self, cfg: Mapping[str, Any], key: str, path: str,
                 default: Any = _MISSING) -> bool:
        """``boolean(cfg[key])``; ``default`` if absent."""
        p, value, found = self._lookup(cfg, key, path, default)
        return self.boolean(value, p) if found else value

    def get_str(self, cfg: Mapping[str, Any], key: str, path: str, default: Any = _MISSING,
                *, empty: bool = False, choices: Iterable[str] | None = None) -> str:
        """``string(cfg[key], empty=empty, choices=choices)``; ``default`` if absent."""
        p, value, found = self._lookup(cfg, key, path, default)
        return self.string(value, p, empty=empty, choices=choices) if found else value

    def get_choice(self, cfg: Mapping[str, Any], key: str, path: str, allowed: Iterable[str],
                   default: Any = _MISSING) -> Any:
        """``choice(cfg[key], allowed)``; ``default`` if absent."""
        p, value, found = self._lookup(cfg, key, path, default)
        return self.choice(value, p, allowed) if found else value

    def get_vector(self, cfg: Mapping[str, Any], key: str, path: str, length: int,
                   default: Any = _MISSING, *, unit: str = "") -> np.ndarray | None:
        """``vector(cfg[key], length)``; ``default`` (as a float array, or None) if absent."""
        p, value, found = self._lookup(cfg, key, path, default)
        if not found:
            return None if value is None else np.asarray(value, dtype=float)
        return self.vector(value, p, length, unit=unit)

    def get_list(self, cfg: Mapping[str, Any], key: str, path: str,
                 default: Any = _MISSING) -> list:
        """``cfg[key]`` if it is a list; ``default`` if absent."""
        p, value, found = self._lookup(cfg, key, path, default)
        if found and not isinstance(value, list):
            raise ConfigError(p, f"must be a list, got {type(value).__name__}")
        return value


#: The default reader (the task file's message texts); its methods are this module's
#: functions of the same names.
DEFAULT = Reader()
mapping = DEFAULT.mapping
check_keys = DEFAULT.check_keys
number = DEFAULT.number
integer = DEFAULT.integer
boolean = DEFAULT.boolean
string = DEFAULT.string
choice = DEFAULT.choice
vector = DEFAULT.vector
get_float = DEFAULT.get_float
get_int = DEFAULT.get_int
get_bool = DEFAULT.get_bool
get_str = DEFAULT.get_str
get_choice = DEFAULT.get_choice
get_vector = DEFAULT.get_vector
get_list = DEFAULT.get_list
