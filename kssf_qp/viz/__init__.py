"""Viewing runs: meshcat live view, self-contained HTML recordings (see also kssf_qp.plots).

Modules (import them directly; this package does not import meshcat on its own). Runs
are read with :mod:`kssf_qp.sim.run_file` (``RunData``, ``load_run``, ``as_run``).

* :mod:`kssf_qp.viz.recording`: ``write_recording(path_html, pin_model, visual_model, run,
  fps=25) -> RecordingInfo`` -- offline HTML, meshcat viewer inlined, seekable player
* :mod:`kssf_qp.viz.live`: ``LiveViewer(pin_model, visual_model, sources_meta,
  control_points, arms, ...)`` with ``update(q, source_T, cp_pos, dp0, m)`` and ``close()``
* :mod:`kssf_qp.viz.scene`: the shared scene content (nodes, colours, per-frame transforms)
* :mod:`kssf_qp.viz.browser`: headless chromium screenshots of a recording
* helpers: ``robot_meshes`` (visual meshes, decimation), ``arrows`` (dp0 arrows),
  ``colors`` (m -> red/green), ``server`` (meshcat server process), ``frame_slot`` and
  ``live_sender`` (the live view's shared-memory mailbox and sender process),
  ``player_js`` (the recording's JavaScript player)
"""
