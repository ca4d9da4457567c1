"""Self-contained HTML recording of a run: meshcat's viewer + the scene + a keyframe player.

The file inlines meshcat 0.3.2's viewer (``meshcat/viewer/dist/main.min.js``), every mesh
as float32/uint32 buffers (base64 msgpack meshcat commands) and the per-frame world
matrices of every node, so it plays from ``file://`` offline with no network request.
Frames are run samples taken every ``1/fps`` s (the sample nearest to ``t0 + k/fps``);
the player shows them without interpolation. Content is that of
:mod:`kssf_qp.viz.scene`; the robot links of each arm are also tinted by its m, and the
status line names what the safety layer did on the frame's tick (a protective stop, the
escape planner's motion, the hard rows softened by their largest slack).

Size: about 12 bytes per mesh vertex + 12 per triangle (x 4/3 for base64) plus
``64 * N`` bytes per frame for N nodes; a 10 s Baxter run at 25 fps is about 12 MB.
``max_triangles`` decimates each mesh when a smaller file is wanted.
"""

from __future__ import annotations

import base64
import json
from dataclasses import dataclass
from pathlib import Path

import meshcat
import numpy as np
import umsgpack

from kssf_qp.errors import ConfigError
from kssf_qp.sim.run_file import RunData, as_run
from kssf_qp.viz.player_js import PLAYER_JS
from kssf_qp.viz.scene import SceneLayout, spread_evenly

_MAIN_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"


@dataclass(frozen=True)
class RecordingInfo:
    """What was written: path, frame count, fps [1/s], the frames' sample indices into the
    run (F,), the animated node paths (N,), the robot mesh paths and their vertex counts."""

    path: Path
    n_frames: int
    fps: float
    sample_idx: np.ndarray
    node_paths: list[str]
    robot_paths: list[str]
    robot_vertex_counts: list[int]
    size_bytes: int


def frame_samples(t: np.ndarray, fps: float) -> np.ndarray:
    """(F,) indices of the samples of t (T,) nearest to ``t[0] + k / fps``, k = 0..."""
    t = np.asarray(t, dtype=float)
    n = int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    want = t[0] + np.arange(n) / fps
    hi = np.clip(np.searchsorted(t, want), 1, max(len(t) - 1, 1))
    lo = hi - 1
    if len(t) == 1:
        return np.zeros(n, dtype=np.int64)
    pick_hi = np.abs(t[hi] - want) < np.abs(want - t[lo])
    return np.where(pick_hi, hi, lo).astype(np.int64)


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=np.float32).tobytes()).decode()


def write_recording(
    path_html: str | Path,
    pin_model,
    visual_model,
    run: RunData | dict | str | Path,
    fps: float = 25.0,
    *,
    title: str | None = None,
    arrow_max_len_m: float = 0.3,
    max_triangles: int | None = None,
) -> RecordingInfo:
    """Write ``run`` as a self-contained HTML animation; returns a :class:`RecordingInfo`.

    ``pin_model``/``visual_model``: the Pinocchio model whose configuration ``run.q``
    holds (nq columns) and its visual GeometryModel. ``run``: a RunData, a ``run.npz`` path
    or the simulator's dict (see :func:`~kssf_qp.sim.run_file.as_run`). ``fps`` > 0.
    """
    run = as_run(run)
    if not (np.isfinite(fps) and fps > 0):
        raise ConfigError("fps", f"must be > 0 [1/s], got {fps}")
    if run.q.shape[1] != pin_model.nq:
        raise ConfigError(
            "run.q", f"has {run.q.shape[1]} columns but the model has nq = {pin_model.nq}"
        )
    if not _MAIN_JS.is_file():
        raise ConfigError(str(_MAIN_JS), "meshcat's viewer script is missing")
    layout = SceneLayout(
        pin_model,
        visual_model,
        run.sources,
        run.control_points,
        run.arms,
        arrow_max_len_m=arrow_max_len_m,
        max_triangles=max_triangles,
    )
    norms = np.linalg.norm(run.dp0, axis=-1)
    finite = norms[np.isfinite(norms)]
    layout.arrow_ref = float(finite.max()) if finite.size and finite.max() > 0 else None

    idx = frame_samples(run.t, fps)
    frames = np.array([layout.transforms(run.q[i], run.source_T[i], run.cp_pos[i], run.dp0[i])
                       for i in idx])  # (F, N, 4, 4)
    mats = frames.transpose(0, 1, 3, 2).reshape(len(idx), -1, 16).astype(np.float32)  # col-major
    m = run.m[idx]
    # per frame and tinted node: its colour (computed here, so Python and JS agree)
    tint_rgb = np.array(
        [[layout.color_of(nc, m_k) for nc in layout.colors] for m_k in m], dtype=float
    ).reshape(len(idx), len(layout.colors), 3)

    # the framing holds the arrows too (at most 60 frames of them, evenly spread)
    tips = layout.arrow_tips(spread_evenly(frames, 60))
    cmds = layout.static_commands(run.m[0]) + layout.camera_commands(
        run.q[idx], run.source_T[idx], tips)
    scene = [base64.b64encode(umsgpack.packb(c.lower())).decode() for c in cmds]
    data = {
        "fps": float(fps),
        "times": [float(x) for x in run.t[idx]],
        "paths": ["meshcat/" + p for p in layout.node_paths],
        "arms": [a.name for a in run.arms],
        "tints": ["meshcat/" + c.path for c in layout.colors],
        "mats": _b64(mats),
        "rgb": _b64(tint_rgb),
        "m": _b64(np.nan_to_num(m, nan=-1.0)),
        # per frame what the safety layer did: protective stop, escape motion, rows' slack
        "safety": _b64(np.stack([run.stopped[idx], run.escape[idx],
                                 np.nan_to_num(run.slack[idx], nan=0.0)], axis=1)),
    }
    name = title or f"kssf-qp: {run.meta.get('task', '')} / {run.meta.get('controller', '')}"
    legend = "".join(
        f'<div><span class="kssf-key" style="background: {c}"></span>{_html_escape(t)}</div>'
        for c, t in layout.legend()) + f"<div>{_html_escape(STATUS_LEGEND)}</div>"
    html = _HTML.format(
        title=_html_escape(name),
        legend=legend,
        main_js=_MAIN_JS.read_text(encoding="utf-8"),
        scene_json=_js_json(scene),
        data_json=_js_json(data),
        player_js=PLAYER_JS,
    )
    path = Path(path_html)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return RecordingInfo(
        path=path,
        n_frames=len(idx),
        fps=float(fps),
        sample_idx=idx,
        node_paths=list(layout.node_paths),
        robot_paths=list(layout.robot_paths),
        robot_vertex_counts=[int(mm.vertices.shape[0]) for mm in layout.meshes],
        size_bytes=path.stat().st_size,
    )


def _js_json(x) -> str:
    return json.dumps(x, separators=(",", ":")).replace("</", "<\\/")


def _html_escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


#: the legend's line on the status line (``player_js``)
STATUS_LEGEND = ("bottom line: t, each arm's m, and what the safety layer did on that tick: "
                 "protective stop; escape motion (the planner's motion sent instead of the "
                 "command); rows softened by X m/s (the hard rows' largest slack: the source "
                 "is faster than the arm can escape, which is when the planner may act)")

_HTML = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
  body {{ margin: 0; font-family: sans-serif; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
  #kssf-bar {{ position: absolute; left: 0; right: 0; bottom: 0; display: none; gap: 12px;
    align-items: center; padding: 6px 12px; background: rgba(0,0,0,0.55); color: #fff;
    font-size: 14px; }}
  #kssf-slider {{ flex: 1; }}
  #kssf-time {{ flex: 0 0 7em; white-space: nowrap; }}
  #kssf-m {{ flex: 0 0 38em; white-space: nowrap; overflow: hidden; text-overflow: ellipsis; }}
  #kssf-title {{ position: absolute; left: 12px; top: 8px; color: #fff;
    text-shadow: 0 0 3px #000; font-size: 15px; }}
  #kssf-legend {{ position: absolute; left: 12px; bottom: 44px; max-width: 380px; color: #fff;
    background: rgba(0,0,0,0.45); padding: 6px 8px; font-size: 12px; line-height: 1.5; }}
  .kssf-key {{ display: inline-block; width: 22px; height: 10px; margin-right: 6px;
    vertical-align: middle; border: 1px solid rgba(255,255,255,0.6); }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="kssf-title">{title}</div>
<div id="kssf-legend">{legend}</div>
<div id="kssf-bar"><button id="kssf-play">play</button>
  <input id="kssf-slider" type="range" min="0" max="0" step="1" value="0">
  <span id="kssf-time"></span><span id="kssf-m"></span></div>
<script>
{main_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var KSSF_SCENE = {scene_json};
var KSSF_DATA = {data_json};
</script>
<script>
{player_js}
</script>
</body>
</html>
"""
