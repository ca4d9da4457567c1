"""``kssf-qp field``: build coefficient libraries and evaluate fields from the shell.

``kssf-qp field build MESH -o FILE [--gamma G] [--weighting W] [--scale S]`` reads a mesh
file (STL, OBJ, PLY, COLLADA ``.dae``), computes its moments and writes a library
(:mod:`kssf_qp.field.library`).

``kssf-qp field eval FILE_OR_MESH --point X Y Z [--velocity VX VY VZ] [--gamma G]
[--scale S] [--weighting W]`` prints CSF, its gradient and the evasive displacement
(eq. 11 before the rotation to world) at a body-frame point. ``FILE_OR_MESH`` is a
library written by ``build`` (``--gamma`` then overrides its gamma) or a mesh file.
When the field is not positive there (gamma below eq. 2's bound) the displacement is
reported as undefined and the exit code is 1.
"""

from __future__ import annotations

import argparse
import zipfile

import numpy as np

from kssf_qp.errors import FieldInputError
from kssf_qp.field import WEIGHTINGS, SafetyField

DEFAULT_GAMMA = 1.0  # [m^2/s]


def register(subparsers) -> None:
    """Add the ``field`` command group (``build``, ``eval``) to ``subparsers``."""
    p = subparsers.add_parser("field", help="build / evaluate safety-field coefficient libraries")
    sub = p.add_subparsers(dest="field_command", metavar="SUBCOMMAND")
    sub.required = True

    b = sub.add_parser("build", help="mesh file -> coefficient library")
    b.add_argument("mesh", metavar="MESH", help="mesh file (STL, OBJ, PLY, DAE, ...)")
    b.add_argument("-o", "--output", required=True, metavar="FILE", help="library to write")
    _add_field_options(b)
    b.set_defaults(func=run_build)

    e = sub.add_parser("eval", help="evaluate CSF, gradient, evasive displacement at a point")
    e.add_argument("source", metavar="FILE_OR_MESH", help="library from 'field build' or a mesh")
    e.add_argument("--point", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"),
                   help="body-frame position [m]")  # fmt: skip
    e.add_argument("--velocity", nargs=3, type=float, default=None,
                   metavar=("VX", "VY", "VZ"),
                   help="body-frame velocity relative to the source [m/s] "
                   "(default: static field)")  # fmt: skip
    _add_field_options(e, gamma_default=None)
    e.set_defaults(func=run_eval)


def _add_field_options(p: argparse.ArgumentParser, gamma_default=DEFAULT_GAMMA) -> None:
    p.add_argument("--gamma", type=float, default=gamma_default,
                   help=f"eq. 1 gamma [m^2/s] (default {DEFAULT_GAMMA}; for a library, "
                   "its stored gamma)")  # fmt: skip
    p.add_argument("--weighting", choices=WEIGHTINGS, default="triangle",
                   help="triangle: eq. 8 (1/N); area: surface average "
                   "(default triangle)")  # fmt: skip
    p.add_argument("--scale", type=float, default=1.0,
                   help="multiply mesh vertices by this (file unit -> m, default 1)")  # fmt: skip


def run_build(args: argparse.Namespace) -> int:
    field = SafetyField.from_file(args.mesh, args.gamma, scale=args.scale, weighting=args.weighting)
    path = field.save(args.output)
    print(f"wrote {path}")
    _print_summary(field)
    return 0


def _is_library(path: str) -> bool:
    try:
        with zipfile.ZipFile(path) as z:
            return "format.npy" in z.namelist()
    except (OSError, zipfile.BadZipFile):
        return False


def run_eval(args: argparse.Namespace) -> int:
    if _is_library(args.source):
        field = SafetyField.load(args.source)
        if args.gamma is not None:
            field = field.with_gamma(args.gamma)
    else:
        gamma = DEFAULT_GAMMA if args.gamma is None else args.gamma
        field = SafetyField.from_file(
            args.source, gamma, scale=args.scale, weighting=args.weighting
        )
    _print_summary(field)
    r = np.array(args.point)
    v = None if args.velocity is None else np.array(args.velocity)
    value = field.value(r, v)
    grad = field.gradient(r, v)
    bound = field.gamma_lower_bound(r, v)
    print(f"point r [m]            {_fmt(r)}")
    print(f"velocity v [m/s]       {_fmt(np.zeros(3) if v is None else v)}")
    print(f"CSF                    {value:.10g}")
    print(f"gradient dCSF/dr       {_fmt(grad)}")
    print(f"eq. 2 gamma bound      {bound:.6g}  (gamma = {field.gamma:g})")
    try:
        disp = field.evasive_displacement(r, v)
    except FieldInputError as exc:
        print(f"evasive displacement   undefined: {exc}")
        return 1
    print(f"evasive displacement   {_fmt(disp)}")
    return 0


def _fmt(x) -> str:
    return " ".join(f"{float(c): .10g}" for c in x)


def _print_summary(field: SafetyField) -> None:
    print(
        f"field: {field.n_triangles} triangles ({field.n_dropped} degenerate dropped), "
        f"weighting {field.weighting}, gamma {field.gamma:g} m^2/s, area {field.area:.6g} m^2, "
        f"bounding radius {field.bounding_radius:.6g} m"
    )
    print(f"m1 [m]                 {_fmt(field.m1)}")
