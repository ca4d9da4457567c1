"""``kssf-qp bench field``: the paper's fig. 5 on this machine, plus batched evaluation.

Off-line (fig. 5a): time of :meth:`SafetyField.from_mesh` (validation + moments) against
the number of triangles N, from the 12-triangle box through 1->4 subdivisions of it, a
real robot link from example-robot-data (Panda ``link1.dae``, 12,516 triangles; the
paper's link had 10,662) and a 10^6-triangle torus. On-line (fig. 5b): one point from
Python (scalar path) for each of those fields, and :class:`FieldBank` batches of 10^2 to
10^5 (point, source) pairs, value only and value+gradient, numba and numpy backends, and
the ~300-pair per-tick case. All figures are medians of repeated runs.

JSON keys:

* ``offline``: list of ``{mesh, triangles, seconds, triangles_per_s, online_value_us}``
* ``offline_triangles_per_s_largest`` (at the largest N), ``offline_numpy_1e6_seconds``
  (the numpy reference backend at 10^6)
* ``online_single_us``: ``value(r, v)`` of a (3,) point; ``online_single``: details
* ``online_batched_ns_per_eval``: value+gradient, 10^4 pairs, best backend;
  ``online_batched``: list of ``{pairs, mode, backend, us_per_call, ns_per_eval}``
* ``per_tick``: 300 pairs in one ``FieldBank.evaluate``: ``{backend}_us`` (value,
  gradient, displacement, flags), ``{backend}_value_only_us``, ``to_local_us`` (300
  points, one source); ``targets``; ``machine``; ``clock``; ``wall_s``
* ``safety_field_batched``: ``SafetyField.value`` / ``.gradient`` /
  ``.value_and_gradient`` on ``(N, 3)`` batches beside ``FieldBank.evaluate`` of the same
  field at the same points (value only for ``value``, value+gradient otherwise): list of
  ``{pairs, mode, backend, ns_per_eval, fieldbank_ns_per_eval, ratio_to_fieldbank}``;
  ``safety_field_batched_ratio_max`` is the largest ratio at >= 10^3 points

``--clock cpu`` times with this process's CPU time instead of elapsed time.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np

from kssf_qp._jit import enabled as numba_enabled
from kssf_qp.bench import timing
from kssf_qp.bench.timing import calls_for, estimate
from kssf_qp.field import FieldBank, SafetyField, to_local
from kssf_qp.field.moments import surface_moments
from kssf_qp.field.shapes import box_mesh, subdivide, torus_mesh

BENCH_NAME = "field"
BENCH_HELP = "field off-line/on-line timings (paper fig. 5) and batched evaluation"

TARGETS = {
    "offline_triangles_per_s_min": 5e6,
    "online_single_us_max": 3.0,
    "online_batched_ns_per_eval_max": 25.0,
    "safety_field_batched_ratio_max": 1.5,
}
PANDA_LINK = "panda_description/meshes/visual/link1.dae"
GAMMA = 2.0  # [m^2/s]


_CLOCK = {"name": "wall"}


def median_time(fn, number: int, repeat: int) -> float:
    """:func:`kssf_qp.bench.timing.median_time` with the clock chosen by ``--clock``."""
    return timing.median_time(fn, number, repeat, clock=_CLOCK["name"])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="wall: elapsed time (default); cpu: this process's CPU time (shared machines)",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="small sizes and few repeats (seconds; for smoke tests, not for figures)",
    )


def _panda_link():
    """Panda link1 visual mesh (vertices, faces) or None if the data is not installed."""
    try:
        from kssf_qp.field.mesh_io import load_mesh
        from kssf_qp.robot.data import resolve_robot_file

        return load_mesh(resolve_robot_file(PANDA_LINK))
    except Exception:  # data or pycollada missing: the benchmark runs without it
        return None


def _meshes(quick: bool):
    box = box_mesh([0.3, 0.2, 0.1])
    out = [("box", box)]
    m = box
    levels = 3 if quick else 8
    for k in range(1, levels + 1):
        m = subdivide(*m)
        out.append((f"box/4^{k}", m))
    if not quick:
        link = _panda_link()
        if link is not None:
            out.append(("panda link1.dae", link))
            for k in (1, 2, 3):  # the real link, subdivided up to ~8e5 triangles
                link = subdivide(*link)
                out.append((f"link1/4^{k}", link))
        out.append(("torus 500x1000", torus_mesh(500, 1000)))
    out.sort(key=lambda item: item[1].faces.shape[0])
    return out


def _offline(meshes, quick: bool):
    rows = []
    r = np.array([0.4, 0.3, 0.2])
    v = np.array([0.2, -0.1, 0.3])
    for name, (verts, faces) in meshes:
        n = faces.shape[0]
        repeat = 3 if quick else (5 if n > 100_000 else 11)

        def build(verts=verts, faces=faces):
            return SafetyField.from_mesh(verts, faces, GAMMA)

        per = estimate(build)
        seconds = median_time(build, calls_for(per, 0.05), repeat)
        field = build()
        online = median_time(lambda f=field: f.value(r, v), 2000, 5 if not quick else 2)
        rows.append(
            {
                "mesh": name,
                "triangles": int(n),
                "seconds": seconds,
                "triangles_per_s": n / seconds,
                "online_value_us": online * 1e6,
            }
        )
    return rows


def _single(field: SafetyField, quick: bool):
    r = np.array([0.4, 0.3, 0.2])
    v = np.array([0.2, -0.1, 0.3])
    number, repeat = (2000, 3) if quick else (20000, 7)
    cases = {
        "value_us": lambda: field.value(r, v),
        "value_static_us": lambda: field.value(r),
        "value_list_us": lambda: field.value([0.4, 0.3, 0.2], [0.2, -0.1, 0.3]),
        "gradient_us": lambda: field.gradient(r, v),
        "evasive_displacement_us": lambda: field.evasive_displacement(r, v),
    }
    out = {k: median_time(fn, number, repeat) * 1e6 for k, fn in cases.items()}
    out["path"] = "SafetyField scalar path (r, v of shape (3,), numpy arrays)"
    return out


def _batched(fields, quick: bool):
    rng = np.random.default_rng(0)
    sizes = [100, 1000] if quick else [100, 1000, 10_000, 100_000]
    backends = ["numba", "numpy"] if numba_enabled() else ["numpy"]
    banks = {b: FieldBank(fields, backend=b) for b in backends}
    rows = []
    for k in sizes:
        idx = rng.integers(0, len(fields), k)
        r = rng.normal(size=(k, 3)) * 0.5 + 0.6
        v = rng.normal(size=(k, 3)) * 0.3
        for b, bank in banks.items():
            for mode, grad in (("value", False), ("value+gradient", True)):

                def call(bank=bank, idx=idx, r=r, v=v, grad=grad):
                    return bank.evaluate(idx, r, v, gradient=grad)

                per = estimate(call)
                t = median_time(call, calls_for(per, 0.02), 3 if quick else 7)
                rows.append(
                    {
                        "pairs": k,
                        "mode": mode,
                        "backend": b,
                        "us_per_call": t * 1e6,
                        "ns_per_eval": t / k * 1e9,
                    }
                )
    return rows


def _safety_field_batched(field: SafetyField, quick: bool):
    """SafetyField's batch methods vs FieldBank.evaluate on one field, same points."""
    rng = np.random.default_rng(2)
    backend = "numba" if numba_enabled() else "numpy"
    bank = FieldBank([field], backend=backend)
    rows = []
    for k in [100, 1000] if quick else [100, 1000, 10_000, 100_000]:
        r = rng.normal(size=(k, 3)) * 0.5 + 0.6
        v = rng.normal(size=(k, 3)) * 0.3
        rows += _field_vs_bank(field, bank, r, v, 3 if quick else 7, backend)
    return rows


def _field_vs_bank(field, bank, r, v, repeat: int, backend: str) -> list[dict]:
    k = r.shape[0]
    idx = np.zeros(k, dtype=np.int64)

    def per_eval(fn):
        return median_time(fn, calls_for(estimate(fn), 0.02), repeat) / k * 1e9

    bank_ns = {
        False: per_eval(lambda: bank.evaluate(idx, r, v, gradient=False)),
        True: per_eval(lambda: bank.evaluate(idx, r, v, gradient=True)),
    }
    rows = []
    for mode, fn, grad in (
        ("value", lambda: field.value(r, v), False),
        ("gradient", lambda: field.gradient(r, v), True),
        ("value_and_gradient", lambda: field.value_and_gradient(r, v), True),
    ):
        ns = per_eval(fn)
        rows.append({"pairs": k, "mode": mode, "backend": backend, "ns_per_eval": ns,
                     "fieldbank_ns_per_eval": bank_ns[grad],
                     "ratio_to_fieldbank": ns / bank_ns[grad]})
    return rows


def _per_tick(fields, quick: bool):
    rng = np.random.default_rng(1)
    k = 300
    idx = rng.integers(0, len(fields), k)
    r_w = rng.normal(size=(k, 3)) * 0.5 + 0.6
    v_w = rng.normal(size=(k, 3)) * 0.3
    T = np.eye(4)
    T[:3, 3] = (0.1, 0.2, 0.3)
    out = {"pairs": k}
    number, repeat = (200, 3) if quick else (2000, 7)
    for b in ["numba", "numpy"] if numba_enabled() else ["numpy"]:
        bank = FieldBank(fields, backend=b)
        out[f"{b}_us"] = (
            median_time(lambda bank=bank: bank.evaluate(idx, r_w, v_w), number, repeat) * 1e6
        )
        out[f"{b}_value_only_us"] = (
            median_time(
                lambda bank=bank: bank.evaluate(idx, r_w, v_w, gradient=False), number, repeat
            )
            * 1e6
        )
    out["to_local_us"] = (
        median_time(
            lambda: to_local(T, np.zeros(3), np.array([0, 0, 0.5]), r_w, v_w), number, repeat
        )
        * 1e6
    )
    return out


def _offline_numpy_1e6(quick: bool):
    if quick:
        return None
    m = torus_mesh(500, 1000)
    return median_time(lambda: surface_moments(m.vertices, m.faces, backend="numpy"), 1, 3)


def run(args: argparse.Namespace) -> dict:
    quick = bool(getattr(args, "quick", False))
    _CLOCK["name"] = getattr(args, "clock", "wall")
    t0 = time.perf_counter()
    SafetyField.box([1, 1, 1], 1.0)  # loads the compiled kernels before timing
    meshes = _meshes(quick)
    offline = _offline(meshes, quick)
    fields = [SafetyField.from_mesh(*m, GAMMA) for _, m in meshes[:4]]
    single = _single(fields[-1], quick)
    batched = _batched(fields, quick)
    pick = [
        x
        for x in batched
        if x["mode"] == "value+gradient" and x["pairs"] == (1000 if quick else 10_000)
    ]
    headline = min(pick, key=lambda x: x["ns_per_eval"])
    result = {
        "offline": offline,
        "offline_numpy_1e6_seconds": _offline_numpy_1e6(quick),
        "offline_triangles_per_s_largest": max(offline, key=lambda r: r["triangles"])[
            "triangles_per_s"
        ],
        "online_single_us": single["value_us"],
        "online_single": single,
        "online_batched_ns_per_eval": headline["ns_per_eval"],
        "online_batched_backend": headline["backend"],
        "online_batched": batched,
        "per_tick": _per_tick(fields, quick),
        "safety_field_batched": _safety_field_batched(fields[-1], quick),
        "targets": TARGETS,
        "quick": quick,
        "clock": _CLOCK["name"],
        "machine": _machine(),
        "wall_s": None,
    }
    result["safety_field_batched_ratio_max"] = max(
        x["ratio_to_fieldbank"] for x in result["safety_field_batched"] if x["pairs"] >= 1000
    )
    result["wall_s"] = time.perf_counter() - t0
    _print(result)
    return result


def _machine():
    info = {
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
        "numba": None,
    }
    if numba_enabled():
        import numba

        info["numba"] = numba.__version__
    return info


def _print(res: dict) -> None:
    print("off-line (SafetyField.from_mesh), medians:")
    print(f"  {'mesh':18s} {'N':>9s} {'seconds':>11s} {'Mtri/s':>8s} {'on-line us':>10s}")
    for row in res["offline"]:
        print(
            f"  {row['mesh']:18s} {row['triangles']:9d} {row['seconds']:11.3e} "
            f"{row['triangles_per_s'] / 1e6:8.2f} {row['online_value_us']:10.2f}"
        )
    if res["offline_numpy_1e6_seconds"]:
        print(f"  numpy backend, 1e6 triangles: {res['offline_numpy_1e6_seconds']:.3f} s")
    s = res["online_single"]
    print(
        f"on-line single point: value {s['value_us']:.2f} us, "
        f"static {s['value_static_us']:.2f} us, "
        f"gradient {s['gradient_us']:.2f} us, evasive displacement "
        f"{s['evasive_displacement_us']:.2f} us"
    )
    print("batched FieldBank.evaluate:")
    for row in res["online_batched"]:
        print(
            f"  {row['pairs']:7d} pairs {row['mode']:15s} {row['backend']:6s} "
            f"{row['us_per_call']:10.1f} us/call {row['ns_per_eval']:8.1f} ns/eval"
        )
    print("batched SafetyField (one field) vs FieldBank.evaluate, same points:")
    for row in res["safety_field_batched"]:
        print(
            f"  {row['pairs']:7d} points {row['mode']:19s} {row['backend']:6s} "
            f"{row['ns_per_eval']:8.1f} ns/eval, FieldBank {row['fieldbank_ns_per_eval']:8.1f}"
            f" ns/eval, ratio {row['ratio_to_fieldbank']:.2f}"
        )
    pt = res["per_tick"]
    print(
        "per tick (300 pairs): " + ", ".join(f"{k} {v:.1f}" for k, v in pt.items() if k != "pairs")
    )
    print(f"machine load average (1 min) at the end: {res['machine']['load_average_1min']}")
    t = res["targets"]
    largest = max(res["offline"], key=lambda r: r["triangles"])
    print(
        "targets: off-line >= {:.0f} Mtri/s: {:.1f} (N = {}); single <= {} us: {:.2f}; "
        "batched <= {} ns: {:.1f}; SafetyField/FieldBank <= {}: {:.2f}".format(
            t["offline_triangles_per_s_min"] / 1e6,
            largest["triangles_per_s"] / 1e6,
            largest["triangles"],
            t["online_single_us_max"],
            res["online_single_us"],
            t["online_batched_ns_per_eval_max"],
            res["online_batched_ns_per_eval"],
            t["safety_field_batched_ratio_max"],
            res["safety_field_batched_ratio_max"],
        )
    )
