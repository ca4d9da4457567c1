"""The declarative description of a YAML schema: :class:`Key` (one key) and :class:`Block`
(one mapping of keys, or a choice of mappings by their ``type``).

Two ways to write a schema's table, one per kind of reader:

* a record read into a frozen dataclass (the controller parameters) declares each key as a
  field written with :func:`key` -- ``k_v: float = key(0.05, "gain of ...", unit="rad/s",
  gt=0)`` -- and :func:`dataclass_block` turns the fields into a :class:`Block` (name and
  default from the field, type from its annotation, the rest from the metadata); a field
  written without :func:`key` still appears, with an empty description (a test rejects it);
* a hand-written reader (task file, sources, robot file) reads its key tuples from a
  :class:`Block` declared next to it (``BOX_KEYS = BOX.names``).

The reference pages (``kssf-qp schema task --markdown``) and the JSON Schema
(``kssf-qp schema task``) are rendered from these blocks, and ``tests/test_schema.py``
probes every block against its reader (same keys, bounds and choices enforced), so the
documents cannot drift from the code.

Value types (``Key.type``; alternatives joined by ``|``, e.g. ``number|vector``):
``number``, ``integer``, ``boolean``, ``string``, ``null``, ``vector3`` (a list of 3
numbers; ``vectorN`` likewise), ``vector`` (a list of numbers), ``names`` (a list of
strings), ``mapping`` (the keys of ``block``), ``list`` (a list of ``block`` mappings),
``map`` (names chosen by the user -> ``values``, or -> ``block`` mappings, or with
``values="list"`` -> lists of ``block`` mappings), ``levels`` (hqp's list of levels of
tasks), ``any``.

Layering: no imports from the package, so every layer may declare its table here.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: The default of a key that must be given.
REQUIRED: Any = _Required()

#: Scalar value types (anything else is a composite listed in the module docstring).
SCALARS = ("number", "integer", "boolean", "string", "null", "any")


@dataclass(frozen=True)
class Key:
    """One key of a mapping.

    ``type``: see the module docstring; ``doc``: what the value means and how to choose it;
    ``default``: the value used when the key is absent (:data:`REQUIRED`: it must be given),
    ``default_doc`` replaces it in the documents when the default is computed ("the control
    period"); ``unit``: SI unit of a number or of a vector's entries; ``gt``/``ge``/``lt``/
    ``le``: bounds of a number (of every entry of a vector) that the reader enforces;
    ``allowed``: the strings a ``string`` may be; ``block``: the keys of a ``mapping``, of a
    ``list``'s items or of a ``map``'s values; ``values``: the value type of a ``map`` of
    scalars; ``example``: a value used when a test builds a minimal valid mapping.
    """

    name: str
    type: str
    doc: str
    default: Any = REQUIRED
    default_doc: str = ""
    unit: str = ""
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    allowed: tuple[Any, ...] = ()
    block: Block | None = None
    values: str = ""
    example: Any = None

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def types(self) -> tuple[str, ...]:
        return tuple(self.type.split("|"))

    def range_text(self) -> str:
        """The bounds as text: ``> 0``, ``>= 1``, ``(0, 1]``; empty without bounds."""
        lo = ("(", self.gt) if self.gt is not None else ("[", self.ge) if self.ge is not None \
            else None
        hi = (")", self.lt) if self.lt is not None else ("]", self.le) if self.le is not None \
            else None
        if lo and hi:
            return f"{lo[0]}{lo[1]:g}, {hi[1]:g}{hi[0]}"
        if lo:
            return f"{'>' if lo[0] == '(' else '>='} {lo[1]:g}"
        if hi:
            return f"{'<' if hi[0] == ')' else '<='} {hi[1]:g}"
        return ""


@dataclass(frozen=True)
class Block:
    """A mapping of :class:`Key` s (``keys``), or a choice among mappings by the value of
    their ``tag`` key (``variants``: ``(tag value, Block)`` pairs, e.g. the source types).

    ``anchor``: a unique id (Markdown anchor, JSON Schema ``$defs`` name); ``title``: the
    heading; ``doc``: the text under it; ``example``: a YAML snippet of this block alone;
    ``cls``: the dataclass read by ``cls.from_config(mapping, path)`` when the block was made
    by :func:`dataclass_block`; ``open_keys``: the mapping's keys are the user's names (a
    ``map``), ``keys`` then holds none.
    """

    anchor: str
    title: str
    keys: tuple[Key, ...] = ()
    doc: str = ""
    example: str = ""
    variants: tuple[tuple[str, Block], ...] = ()
    tag: str = "type"
    cls: Any = None

    @property
    def names(self) -> tuple[str, ...]:
        """The key names, in the table's order (what the reader allows)."""
        return tuple(k.name for k in self.keys)

    def key(self, name: str) -> Key:
        for k in self.keys:
            if k.name == name:
                return k
        raise KeyError(f"{self.anchor}: no key {name!r}")

    def variant(self, tag: str) -> Block:
        return dict(self.variants)[tag]

    def required(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.keys if k.required)

    def children(self) -> Iterator[Block]:
        """The blocks directly below this one (variants, then the keys' blocks)."""
        for _, b in self.variants:
            yield b
        for k in self.keys:
            if k.block is not None:
                yield k.block

    def walk(self) -> Iterator[Block]:
        """This block and every block below it, each once (depth first, in order)."""
        seen: set[str] = set()

        def visit(b: Block) -> Iterator[Block]:
            if b.anchor in seen:
                return
            seen.add(b.anchor)
            yield b
            for c in b.children():
                yield from visit(c)

        yield from visit(self)


# --------------------------------------------------------------------------- dataclasses

_META = "kssf_qp.schema"


def key(default: Any = REQUIRED, doc: str = "", *, factory: Any = None, **meta: Any) -> Any:
    """A dataclass field that documents a config key: ``default`` (or ``factory``, e.g. a
    nested record's class), ``doc`` and the :class:`Key` options in ``meta`` (``unit``,
    ``gt``, ``ge``, ``lt``, ``le``, ``allowed``, ``type``, ``default_doc``, ``example``)."""
    md = {_META: {"doc": doc, **meta}}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=md)
    if default is REQUIRED:
        return dataclasses.field(metadata=md)
    return dataclasses.field(default=default, metadata=md)


_ANNOTATION_TYPES = {"float": "number", "int": "integer", "bool": "boolean", "str": "string",
                     "None": "null"}


def _type_of(annotation: Any) -> str:
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", "")
    parts = [p.strip() for p in str(text).split("|")]
    if all(p in _ANNOTATION_TYPES for p in parts):
        return "|".join(_ANNOTATION_TYPES[p] for p in parts)
    return "any"


def dataclass_block(cls: Any, anchor: str, title: str, *, doc: str = "", example: str = "",
                    skip: tuple[str, ...] = (), extra: tuple[Key, ...] = (),
                    nested: dict[str, Block] | None = None) -> Block:
    """The :class:`Block` of a frozen config dataclass read by ``cls.from_config``.

    One key per field (minus ``skip``), then ``extra`` keys the reader accepts that are no
    field. A field whose default factory is itself a dataclass becomes a ``mapping`` of that
    record's block (anchored ``<anchor of the record>``, shared when reused: ``nested`` maps
    such a class name to a block already built)."""
    nested = {} if nested is None else nested
    keys = []
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        meta = dict(f.metadata.get(_META, {}))
        doc_text = meta.pop("doc", "")
        typ = meta.pop("type", None)
        block = meta.pop("block", None)
        factory = f.default_factory
        if factory is not dataclasses.MISSING and dataclasses.is_dataclass(factory):
            if block is None:
                name = factory.__name__
                if name not in nested:
                    sub = re.sub(r"(?<!^)(?=[A-Z])", "-", name.removesuffix("Config")).lower()
                    nested[name] = dataclass_block(factory, sub, sub, nested=nested)
                block = nested[name]
            default: Any = {}
            meta.setdefault("default_doc", "every key at its default")
            typ = typ or "mapping"
        elif factory is not dataclasses.MISSING:
            default = factory()
        elif f.default is not dataclasses.MISSING:
            default = f.default
        else:
            default = REQUIRED
        keys.append(Key(f.name, typ or _type_of(f.type), doc_text, default, block=block, **meta))
    doc = doc or (cls.__doc__ or "").strip().split("\n\n")[0]
    return Block(anchor, title, tuple(keys) + tuple(extra), doc=" ".join(doc.split()),
                 example=example, cls=cls)
