"""A schema (:class:`~kssf_qp.schema.keys.Block` tree) as a JSON Schema (draft 2020-12)
for editors (the YAML language server reads it: ``# yaml-language-server: $schema=...``).

Every block is a ``$defs`` entry (``additionalProperties: false``, its required keys, a
``oneOf`` of its variants keyed by ``type``); every key carries its description (with unit
and default), bounds, allowed values and default. Cross-key rules (waypoint times
increasing, ee_pose above repulsion, ...) are left to ``kssf-qp validate``.
"""

from __future__ import annotations

from typing import Any

from kssf_qp.schema.keys import Block, Key
from kssf_qp.schema.markdown import default_text

DRAFT = "https://json-schema.org/draft/2020-12/schema"


def _ref(b: Block) -> dict:
    return {"$ref": f"#/$defs/{b.anchor}"}


def _number(k: Key, kind: str = "number") -> dict:
    s: dict[str, Any] = {"type": kind}
    for bound, name in ((k.gt, "exclusiveMinimum"), (k.ge, "minimum"),
                        (k.lt, "exclusiveMaximum"), (k.le, "maximum")):
        if bound is not None:
            s[name] = bound
    return s


def _string(k: Key) -> dict:
    return {"type": "string", "enum": list(k.allowed)} if k.allowed else {"type": "string"}


def _scalar(k: Key, t: str) -> dict:
    if t in ("number", "integer"):
        return _number(k, t)
    if t == "string":
        return _string(k)
    if t in ("boolean", "null"):
        return {"type": t}
    if t.startswith("vector"):
        s: dict[str, Any] = {"type": "array", "items": _number(k)}
        if t[6:].isdigit():
            s["minItems"] = s["maxItems"] = int(t[6:])
        return s
    if t == "names":
        return {"type": "array", "items": {"type": "string"}}
    return {}


def _alternative(k: Key, t: str) -> dict:
    b = k.block
    if t == "mapping":
        return _ref(b) if b else {"type": "object"}
    if t == "list":
        return {"type": "array", "items": _ref(b)} if b else {"type": "array"}
    if t == "levels":
        task = {"anyOf": [_ref(b), _string(b.key("type"))]}
        return {"type": "array", "minItems": 1,
                "items": {"anyOf": [task, {"type": "array", "minItems": 1, "items": task}]}}
    if t == "map" and k.values == "list":
        return {"type": "object", "additionalProperties": {"type": "array", "items": _ref(b)}}
    if t == "map":
        values = []
        if k.values:
            values.append(_scalar(k, k.values))
        if b:
            values.append(_ref(b))
        value = values[0] if len(values) == 1 else {"anyOf": values} if values else {}
        return {"type": "object", "additionalProperties": value}
    return _scalar(k, t)


def _plain(v: Any) -> Any:
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if isinstance(v, list):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {str(a): _plain(x) for a, x in v.items()}
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    raise TypeError(v)


def key_schema(k: Key) -> dict:
    """The JSON Schema of one key's value."""
    alts = [_alternative(k, t) for t in k.types]
    s = alts[0] if len(alts) == 1 else {"anyOf": alts}
    desc = k.doc + (f" [{k.unit}]" if k.unit else "")
    desc += f" Default: {default_text(k).replace('**', '').replace('`', '')}."
    s = {**s, "description": desc.strip()}
    if not k.required and not k.default_doc:
        try:
            s["default"] = _plain(k.default)
        except TypeError:
            pass
    return s


def block_schema(b: Block) -> dict:
    """The JSON Schema of one block (an object, or a ``oneOf`` of its variants)."""
    if b.variants:
        return {"description": b.doc, "oneOf": [_ref(v) for _, v in b.variants]}
    s: dict[str, Any] = {"type": "object", "title": b.title,
                         "properties": {k.name: key_schema(k) for k in b.keys},
                         "additionalProperties": False}
    if b.anchor == "controllers":  # named variants: any other key, a block of some type
        s["additionalProperties"] = {"anyOf": [_ref(k.block) for k in b.keys if k.block]}
    if b.doc:
        s["description"] = b.doc
    if b.required():
        s["required"] = list(b.required())
    return s


def render(root: Block, schema_id: str) -> dict:
    """The JSON Schema document of ``root`` (every block under ``$defs``)."""
    return {"$schema": DRAFT, "$id": schema_id, "title": root.title, "description": root.doc,
            **_ref(root), "$defs": {b.anchor: block_schema(b) for b in root.walk()}}
