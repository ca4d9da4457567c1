"""Config schemas as data: :class:`~kssf_qp.schema.keys.Key` and
:class:`~kssf_qp.schema.keys.Block` tables (``keys``), the task-file and robot-file trees
built from every layer's tables (``kssf_qp.cli.schema_catalog``), and their renderings as
Markdown reference pages (``markdown``) and JSON Schema (``json_schema``); ``kssf-qp
schema`` prints them."""

from kssf_qp.schema.keys import REQUIRED, Block, Key, dataclass_block, key

__all__ = ["REQUIRED", "Block", "Key", "dataclass_block", "key"]
