"""Run meshcat's ZMQ/WebSocket server bound to one interface (default loopback): ``python -m`` entry point.

meshcat 0.3.2's own launcher listens for browsers on every interface and picks its port itself; this one
keeps meshcat's server (``meshcat.servers.zmqserver.ZMQWebSocketBridge``) and only binds the web port to
``--host`` (127.0.0.1) and ``--port`` (default: meshcat's first free port from 7000). It prints the two
lines meshcat's launcher prints (``zmq_url=...``, ``web_url=...``) and serves until killed.
"""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=None)
    args = parser.parse_args(argv)

    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self):  # noqa: ANN202 - tornado Application
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=args.host, **kw)
            return app

    try:
        bridge = LoopbackBridge(host=args.host, port=args.port)
    except OSError as exc:
        print(f"cannot listen on {args.host}:{args.port}: {exc}", file=sys.stderr)
        return 2
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
