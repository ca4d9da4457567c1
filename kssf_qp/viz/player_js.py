"""The keyframe player of an offline recording (JavaScript, inlined into the HTML).

It runs after meshcat's viewer (``MeshCat.Viewer``) is created and expects two globals:

* ``KSSF_SCENE``: base64 strings, each one msgpack meshcat command (set_object, ...),
  replayed through ``viewer.handle_command_bytearray`` -- exactly what a live view gets.
* ``KSSF_DATA``: ``{fps, times (F,), paths (N,), arms (A,), tints (C,) node paths,
  mats: base64 float32 (F,N,16) column-major world matrices, rgb: base64 float32
  (F,C,3) colour of each tinted node per frame, m: base64 float32 (F,A), safety: base64
  float32 (F,3) per frame stopped (0/1), escape (0/1), the rows' largest slack [m/s]}``.
  The status line shows t, each arm's m, and "protective stop", "escape motion" or "rows
  softened by X m/s" on the frames where that happened.

It exposes ``window.kssfPlayer``: ``ready``, ``nFrames``, ``duration``, ``seek(t)`` (shows
the frame whose time is nearest to t [s] and returns that frame's time), ``frame(k)``,
``play()``, ``pause()``, ``error``. A frame is one sample of the run (no interpolation).

The page opens at the time its address names: ``recording.html#t=4.5`` shows the frame
nearest to t = 4.5 s (also when the fragment changes later, ``hashchange``); moving the
slider or pausing writes the shown time back into the fragment, so the address can be
copied to share that instant.
"""

PLAYER_JS = r"""
(function () {
  "use strict";
  function b64bytes(s) {
    const bin = atob(s);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  function f32(s) { const b = b64bytes(s); return new Float32Array(b.buffer, 0, b.length / 4); }
  const player = { ready: false, error: null, nFrames: 0, duration: 0, current: -1,
                   playing: false };
  window.kssfPlayer = player;
  try {
    for (const cmd of KSSF_SCENE) viewer.handle_command_bytearray(b64bytes(cmd));
    const D = KSSF_DATA;
    const F = D.times.length, N = D.paths.length, A = D.arms.length;
    const mats = f32(D.mats), rgb = f32(D.rgb), mval = f32(D.m);
    const sval = D.safety ? f32(D.safety) : null;
    const split = p => p.split("/").filter(x => x.length);
    const nodes = D.paths.map(p => viewer.scene_tree.find(split(p)));
    const tints = D.tints.map(p => viewer.scene_tree.find(split(p).concat(["<object>"])));
    const C = tints.length;
    player.nFrames = F;
    player.duration = D.times[F - 1] - D.times[0];
    const bar = document.getElementById("kssf-bar");
    const btn = document.getElementById("kssf-play");
    const slider = document.getElementById("kssf-slider");
    const label = document.getElementById("kssf-time");
    const mlabel = document.getElementById("kssf-m");
    slider.max = String(F - 1);
    player.frame = function (k) {
      k = Math.max(0, Math.min(F - 1, Math.round(k)));
      for (let i = 0; i < N; i++) {
        const off = (k * N + i) * 16;
        nodes[i].set_transform(Array.prototype.slice.call(mats, off, off + 16));
      }
      for (let j = 0; j < C; j++) {
        const obj = tints[j].object;
        if (!obj || !obj.material || !obj.material.color) continue;
        const c = (k * C + j) * 3;
        obj.material.color.setRGB(rgb[c], rgb[c + 1], rgb[c + 2]);
      }
      player.current = k;
      slider.value = String(k);
      label.textContent = "t = " + D.times[k].toFixed(3) + " s";
      const parts = [];
      for (let a = 0; a < A; a++) parts.push(D.arms[a] + ": m = " + mval[k * A + a].toFixed(2));
      if (sval) {
        const s = 3 * k;
        if (sval[s] > 0) parts.push("protective stop");
        else if (sval[s + 1] > 0) parts.push("escape motion");
        if (sval[s + 2] > 0) parts.push("rows softened by " + sval[s + 2].toFixed(3) + " m/s");
      }
      mlabel.textContent = parts.join("  |  ");
      viewer.set_dirty();
      return D.times[k];
    };
    player.seek = function (t) {
      let lo = 0, hi = F - 1;
      while (hi - lo > 1) {
        const mid = (lo + hi) >> 1;
        if (D.times[mid] <= t) lo = mid; else hi = mid;
      }
      const k = (Math.abs(D.times[hi] - t) < Math.abs(t - D.times[lo])) ? hi : lo;
      return player.frame(k);
    };
    let t0 = 0, k0 = 0;
    function tick(now) {
      if (!player.playing) return;
      const k = k0 + Math.floor((now - t0) / 1000 * D.fps);
      if (k >= F) { player.frame(F - 1); player.pause(); return; }
      if (k !== player.current) player.frame(k);
      requestAnimationFrame(tick);
    }
    player.play = function () {
      if (player.current >= F - 1) player.frame(0);
      player.playing = true; btn.textContent = "pause";
      t0 = performance.now(); k0 = player.current;
      requestAnimationFrame(tick);
    };
    player.pause = function () { player.playing = false; btn.textContent = "play"; };
    function hashTime() {
      const m = /(?:^#|[#&])t=([-+0-9.eE]+)/.exec(window.location.hash);
      const t = m ? Number(m[1]) : NaN;
      return isFinite(t) ? t : null;
    }
    function writeHash() {
      try {
        history.replaceState(null, "", "#t=" + D.times[player.current].toFixed(3));
      } catch (e) { /* some file:// contexts refuse: the fragment just stays */ }
    }
    const pause = player.pause;
    player.pause = function () { pause(); writeHash(); };
    btn.onclick = () => (player.playing ? player.pause() : player.play());
    slider.oninput = () => { player.pause(); player.frame(Number(slider.value)); writeHash(); };
    window.addEventListener("hashchange", () => {
      const t = hashTime();
      if (t !== null) { player.playing = false; btn.textContent = "play"; player.seek(t); }
    });
    bar.style.display = "flex";
    const t0hash = hashTime();
    player.startTime = t0hash;
    if (t0hash !== null) player.seek(t0hash); else player.frame(0);
    player.ready = true;
  } catch (e) {
    player.error = String(e && e.stack ? e.stack : e);
    console.error("kssf player:", e);
  }
})();
"""
