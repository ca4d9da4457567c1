"""meshcat's server with its web port bound to one address, that exits with its parent.

``python -m kssf_qp.viz.meshcat_serve --host 127.0.0.1 --parent-pid PID`` runs meshcat
0.3.2's ``ZMQWebSocketBridge``, whose ZeroMQ socket binds ``host`` but whose tornado web
server listens on every interface (0.0.0.0) while printing ``host`` in its URL. Here the
web server is bound to ``host`` too, so the printed ``web_url`` is exactly what is
reachable. Every 0.5 s the server checks that ``PID`` (the process that started it) is
still its parent and stops when it is not, so a killed viewer never leaves an orphan server
holding the ports. It prints ``zmq_url=...`` and ``web_url=...`` lines as meshcat's own
server does (:class:`kssf_qp.viz.server.MeshcatServer` reads them).
"""

from __future__ import annotations

import argparse
import os
import sys

#: How often the server checks that its parent is alive [ms].
PARENT_CHECK_MS = 500


def _bridge_class():
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LocalBridge(ZMQWebSocketBridge):
        """The bridge whose web server listens on ``self.host`` only."""

        def make_app(self):
            app = super().make_app()
            listen = app.listen
            host = self.host

            def listen_on_host(port, **kwargs):
                kwargs.setdefault("address", host)
                return listen(port, **kwargs)

            app.listen = listen_on_host
            return app

    return LocalBridge


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m kssf_qp.viz.meshcat_serve")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default %(default)s)")
    parser.add_argument("--parent-pid", type=int, default=None,
                        help="stop when this process is no longer the parent")
    args = parser.parse_args(argv)
    import tornado.ioloop

    bridge = _bridge_class()(host=args.host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    if args.parent_pid is not None:
        def check_parent():
            if os.getppid() != args.parent_pid:
                bridge.ioloop.stop()

        tornado.ioloop.PeriodicCallback(check_parent, PARENT_CHECK_MS).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
