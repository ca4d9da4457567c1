"""``kssf-qp schema task|robot``: a JSON Schema of the task or robot file (for editors), or
with ``--markdown`` the reference page (``docs/TASKS.md``, ``docs/ROBOTS.md``)."""

from __future__ import annotations

import argparse
import json
import sys

from kssf_qp.cli.schema_catalog import DOC_FILES, NAMES


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "schema", help="print the task-file or robot-file schema (JSON Schema or Markdown)",
        description="Print the JSON Schema of a task file or a robot file (point an editor's "
                    "YAML language server at it), or with --markdown its reference page: "
                    + "; ".join(f"kssf-qp schema {n} --markdown > {f}"
                                for n, f in DOC_FILES.items()) + " regenerates the docs.")
    p.add_argument("name", choices=NAMES, help="which schema")
    p.add_argument("--markdown", action="store_true", help="the reference page instead")
    p.set_defaults(func=cmd_schema)


def cmd_schema(args) -> int:
    from kssf_qp.cli import schema_catalog as catalog

    if args.markdown:
        sys.stdout.write(catalog.markdown(args.name))
    else:
        sys.stdout.write(json.dumps(catalog.json_schema(args.name), indent=2) + "\n")
    return 0
