"""Run meshcat's ZMQ/WebSocket server bound to one interface (default loopback): ``python -m`` entry point.

meshcat 0.3.2's own launcher listens for browsers on every interface and picks its port itself; this one
keeps meshcat's server (``meshcat.servers.zmqserver.ZMQWebSocketBridge``) and only binds the web port to
``--host`` (127.0.0.1) and ``--port`` (default: meshcat's first free port from 7000). It prints the two
lines meshcat's launcher prints (``zmq_url=...``, ``web_url=...``) and serves until killed.

It ends with the process that started it, however that one ends (even ``kill -9``), so it never keeps
holding the port: on Linux the kernel sends it SIGTERM when the parent dies (``prctl(PR_SET_PDEATHSIG)``),
and on every system a watcher thread exits when the parent pid changes (the orphan was re-parented).
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
#: How often the watcher thread looks at the parent pid (seconds).
PARENT_POLL_S = 0.5


def _die_with_parent(parent_pid: int) -> None:
    """Arrange to end when ``parent_pid`` (this process's parent at start) ends (module docstring)."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no libc: the watcher thread still runs
            pass

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(0)  # the parent is gone: release the port now (no cleanup is owed to anyone)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=None)
    args = parser.parse_args(argv)
    _die_with_parent(os.getppid())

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
