"""02 -- The field of a real robot link: off-line build, coefficient library, on-line batch.

Loads the Panda's ``link4`` visual mesh from the installed example-robot-data wheel
(located with ``kssf_qp.robot.data``), reduces its ~15k triangles off-line to the surface
moments of eqs. 5-8 (O(N), done once), saves them as a coefficient library (Remark 3.3)
to a temporary folder, loads it back, and evaluates the kinetostatic field (eq. 6) and its
gradient (Remark 2) at a batch of points with ``FieldBank``. The on-line cost does not
depend on N: the same batch on the 12-triangle box of demo 01 costs the same.

Run: ``python demos/02_mesh_field_and_library.py [--mesh REL_PATH] [--points K] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kssf_qp.field import FieldBank, SafetyField
from kssf_qp.field.mesh_io import load_mesh
from kssf_qp.robot.data import resolve_robot_file

GAMMA = 2.75  # [m^2/s]


@dataclass(frozen=True)
class MeshFieldDemo:
    """Measured figures: times [s], sizes [bytes], values [m^4/s]."""

    mesh_file: Path
    n_triangles: int
    build_s: float  # off-line moments, file parsing excluded
    library_bytes: int
    roundtrip_max_abs_diff: float  # loaded vs original field on the batch (0: bit-exact)
    bank_vs_field_max_rel_diff: float  # FieldBank vs SafetyField.value on the batch
    values: np.ndarray  # (K,) CSF of the loaded library at the batch points
    us_per_point_mesh: float
    us_per_point_box: float


def _time_batch(bank: FieldBank, r, v, repeats: int = 20) -> float:
    idx = np.zeros(len(r), dtype=np.int64)
    bank.evaluate(idx, r, v)  # warm-up (numba compile/cache load)
    t0 = time.perf_counter()
    for _ in range(repeats):
        bank.evaluate(idx, r, v)
    return (time.perf_counter() - t0) / repeats / len(r) * 1e6


def main(argv=None) -> MeshFieldDemo:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", default="panda_description/meshes/visual/link4.dae",
                    help="mesh path relative to example-robot-data's robots folder")
    ap.add_argument("--points", type=int, default=20_000, help="batch size K")
    ap.add_argument("--out", type=Path, default=None, help="library folder (default: temp)")
    args = ap.parse_args(argv)
    path = resolve_robot_file(args.mesh, what="mesh")
    mesh = load_mesh(path)
    t0 = time.perf_counter()
    field = SafetyField.from_mesh(mesh.vertices, mesh.faces, GAMMA)
    build_s = time.perf_counter() - t0
    print(f"{path.name}: {field!r}, {field.n_dropped} degenerate triangles dropped")
    print(f"  off-line moments: {build_s * 1e3:.1f} ms; m1 = {field.m1.round(4).tolist()} m, "
          f"bounding radius {field.bounding_radius:.3f} m")

    with tempfile.TemporaryDirectory() as tmp:
        folder = args.out or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        lib = field.save(folder / "panda_link4.kssf.npz")
        size = lib.stat().st_size
        loaded = SafetyField.load(lib)
    print(f"  library {lib.name}: {size / 1024:.0f} kB (moments + the kept mesh for viz/coal)")

    rng = np.random.default_rng(2)
    K = args.points
    r = field.m1 + rng.uniform(-0.6, 0.6, (K, 3))
    v = rng.uniform(-0.5, 0.5, (K, 3))
    values = loaded.value(r, v)
    diff = float(np.max(np.abs(values - field.value(r, v))))
    bank = FieldBank([loaded])
    ev = bank.evaluate(np.zeros(K, dtype=np.int64), r, v)
    rel = float(np.max(np.abs(ev.value - values) / np.abs(values)))
    print(f"  batch of {K} points: CSF in [{values.min():.4f}, {values.max():.4f}], "
          f"{int(ev.valid.sum())} valid, {int(ev.bound_ok.sum())} with eq. 2 guaranteed")
    print(f"  round trip max |loaded - original| = {diff:.1e}; FieldBank vs value: {rel:.1e}")
    us_mesh = _time_batch(bank, r, v)
    us_box = _time_batch(FieldBank([SafetyField.box([0.2, 0.2, 0.2], GAMMA)]), r, v)
    print(f"  on-line ({bank.backend}): {us_mesh:.3f} us/point for N = {field.n_triangles}, "
          f"{us_box:.3f} us/point for the 12-triangle box")
    return MeshFieldDemo(path, field.n_triangles, build_s, size, diff, rel, values,
                         us_mesh, us_box)


if __name__ == "__main__":
    main()
