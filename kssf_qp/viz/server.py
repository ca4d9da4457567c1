"""A meshcat 0.3.2 server process we own, and a ZeroMQ client with timeouts.

The server runs :mod:`kssf_qp.viz.meshcat_serve`: meshcat's server bound to one address
(``127.0.0.1`` by default, so the printed URL is what is reachable and nothing else is),
stopping by itself when the process that started it is gone. Works around the known
traps of meshcat 0.3.2:

* the server's stdout/stderr are pipes; if nobody reads them the server blocks once the
  pipe buffer is full (every websocket open/close prints a line). Two daemon threads
  drain them into a bounded log (``MeshcatServer.log``).
* ``Visualizer.wait()`` leaves the REQ socket in a state that breaks later calls; we never
  call it (``wait_for_client`` polls instead, see ``kssf_qp.viz.live``).
* ``Visualizer.close()`` does not stop the server (it even raises AttributeError in
  0.3.2); ``MeshcatServer.close()`` terminates the server's process group (it is started
  in its own session) and waits for it.
"""

from __future__ import annotations

import collections
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import umsgpack
import zmq

from kssf_qp.errors import KssfError

#: Address the live view binds unless told otherwise (loopback: not reachable from outside).
DEFAULT_HOST = "127.0.0.1"
_PKG_ROOT = str(Path(__file__).resolve().parents[2])


def child_env() -> dict[str, str]:
    """The environment of a viewer child process: ours, with this package importable."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (_PKG_ROOT, env.get("PYTHONPATH", "")) if p)
    return env


_URL_RE = {"zmq_url": re.compile(r"^zmq_url=(.*)$"), "web_url": re.compile(r"^web_url=(.*)$")}


class ViewerError(KssfError):
    """The meshcat server could not be started or stopped answering."""


class MeshcatServer:
    """Start ``python -m kssf_qp.viz.meshcat_serve`` and read its URLs.

    Attributes: ``zmq_url`` (tcp://HOST:PORT), ``web_url`` (http://HOST:PORT/static/),
    ``host``, ``pid``, ``log`` (deque of the last 200 lines it printed). ``host``: the one
    address both ports bind. ``nice`` > 0 lowers the server's CPU priority by that much
    (the live view uses it so the control loop wins).
    """

    def __init__(self, start_timeout_s: float = 20.0, nice: int = 0, host: str = DEFAULT_HOST):
        self.log: collections.deque[str] = collections.deque(maxlen=200)
        self.host = str(host)
        self._proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "kssf_qp.viz.meshcat_serve", "--host", self.host,
             "--parent-pid", str(os.getpid())],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,
            env=child_env(),
        )
        self.pid = self._proc.pid
        if nice > 0:
            try:  # lowering the priority of our own child is always allowed
                os.setpriority(os.PRIO_PROCESS, self.pid, os.getpriority(os.PRIO_PROCESS, 0) + nice)
            except OSError:
                pass
        urls: dict[str, str] = {}
        got = threading.Event()

        def drain(stream, tag):
            for raw in iter(stream.readline, b""):
                line = raw.decode("utf-8", "replace").rstrip()
                self.log.append(f"{tag}: {line}")
                for key, rx in _URL_RE.items():
                    m = rx.match(line)
                    if m:
                        urls[key] = m.group(1)
                if len(urls) == 2:
                    got.set()
            stream.close()

        self._drains = [
            threading.Thread(target=drain, args=(self._proc.stdout, "out"), daemon=True),
            threading.Thread(target=drain, args=(self._proc.stderr, "err"), daemon=True),
        ]
        for th in self._drains:
            th.start()
        deadline = time.monotonic() + start_timeout_s
        while not got.wait(0.05):
            if self._proc.poll() is not None or time.monotonic() > deadline:
                self.close()
                raise ViewerError(
                    "the meshcat server did not start (exit code "
                    f"{self._proc.returncode}); its output: {list(self.log)[-5:]}"
                )
        self.zmq_url = urls["zmq_url"]
        self.web_url = urls["web_url"]

    @property
    def running(self) -> bool:
        return self._proc.poll() is None

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop the server process (SIGTERM to its process group, then SIGKILL)."""
        if self._proc.poll() is None:
            for sig in (signal.SIGTERM, signal.SIGKILL):
                try:
                    os.killpg(self._proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    self._proc.wait(timeout_s)
                    break
                except subprocess.TimeoutExpired:
                    continue
        for th in self._drains:
            th.join(timeout_s)


class MeshcatClient:
    """REQ socket speaking meshcat's command protocol, with send/receive timeouts [ms].

    Use it from one thread only (ZeroMQ sockets are not thread safe).
    """

    def __init__(self, zmq_url: str, timeout_ms: int = 5000):
        self._ctx = zmq.Context.instance()
        self._sock = self._ctx.socket(zmq.REQ)
        self._sock.setsockopt(zmq.LINGER, 0)
        self._sock.setsockopt(zmq.RCVTIMEO, timeout_ms)
        self._sock.setsockopt(zmq.SNDTIMEO, timeout_ms)
        self._sock.connect(zmq_url)

    def send(self, command) -> None:
        """Send a meshcat command object (SetObject, SetTransform, ...) and wait for 'ok'."""
        data = command.lower()
        try:
            self._sock.send_multipart(
                [data["type"].encode(), data["path"].encode(), umsgpack.packb(data)]
            )
            self._sock.recv()
        except zmq.error.Again as exc:
            raise ViewerError("the meshcat server did not answer in time") from exc

    def close(self) -> None:
        self._sock.close(linger=0)
