"""The production server: waitress (threads, a request size limit) with a clean shutdown.

``latte serve`` runs the app here; ``latte serve --dev`` keeps Flask's development server
(with its reloader) for work on the code.  On Ctrl+C or SIGTERM the server stops taking
connections, lets the requests under way finish (a save in flight is written and
answered), flushes their answers and returns.
"""

from __future__ import annotations

import signal
import threading
import time

import waitress
from waitress import wasyncore


class Server:
    """``app`` served by waitress on ``host:port`` (port 0: any free one, see :attr:`port`)."""

    def __init__(self, app, host: str = "127.0.0.1", port: int = 5000, threads: int = 8,
                 drain_seconds: float = 30.0):
        self.drain_seconds = drain_seconds
        # The app answers a body over its limit with its own JSON 413; waitress's limit, far above
        # (it spools large bodies to a temporary file, not memory), only guards the disk: past it
        # the answer is waitress's plain-text 413.
        limit = max(32 * int(app.config["MAX_CONTENT_LENGTH"]), 64 * 1024 * 1024)
        self._server = waitress.create_server(
            app, host=host, port=port, threads=threads, max_request_body_size=limit, ident="latte",
            channel_timeout=60, clear_untrusted_proxy_headers=True)
        self._stopped = threading.Event()
        self._stopping = False

    @property
    def port(self) -> int:
        return int(self._server.effective_port)

    @property
    def url(self) -> str:
        return f"http://{self._server.effective_host}:{self.port}"

    def serve_forever(self, handle_signals: bool = False) -> None:
        """Serve until :meth:`shutdown` (or, with ``handle_signals``, SIGINT / SIGTERM) has drained."""
        if handle_signals:
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, lambda *_: self.shutdown(wait=False))
        try:
            self._server.run()
        finally:
            try:
                self._server.trigger.close()  # its pipe: the loop is over
            except OSError:
                pass
            self._stopped.set()

    def shutdown(self, wait: bool = True) -> None:
        """Stop taking connections, finish the requests under way, answer them and end the loop.
        Safe from a signal handler (``wait=False``: the work runs in a thread of its own)."""
        if not self._stopping:
            self._stopping = True
            threading.Thread(target=self._drain, name="latte-shutdown", daemon=True).start()
        if wait:
            self._stopped.wait()

    def _drain(self) -> None:
        try:
            self._drain_steps()
        except OSError:  # the loop ended meanwhile (its trigger is closed): nothing is left to stop
            self._server._map.clear()  # noqa: SLF001

    def _drain_steps(self) -> None:
        server = self._server
        server.trigger.pull_trigger(lambda: wasyncore.dispatcher.close(server))  # no new connections
        # Requests under way run to their end; none queued behind them is started.
        server.task_dispatcher.shutdown(cancel_pending=True, timeout=self.drain_seconds)
        deadline = time.monotonic() + 5.0
        channels = server._map  # noqa: SLF001  (waitress keeps its connections there)
        while time.monotonic() < deadline and any(getattr(c, "total_outbufs_len", 0) for c in list(channels.values())):
            time.sleep(0.05)  # the loop is sending the last answers

        def end() -> None:
            for channel in list(channels.values()):
                if channel is not server.trigger:
                    channel.handle_close()  # its buffers too
                    for request in (getattr(channel, "request", None), *getattr(channel, "requests", ())):
                        if request is not None:
                            request.close()  # a body spooled to a temporary file
            channels.clear()  # the loop ends with its map

        server.trigger.pull_trigger(end)
