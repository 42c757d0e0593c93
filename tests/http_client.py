"""A client with the Flask test client's calls (get, post, put, open; json=, data=, content_type=,
headers=) that sends real HTTP to the production server (app.server.Server, waitress, as `latte
serve` runs it), so the API tests exercise the server users get."""

from __future__ import annotations

import http.client
import json as jsonlib
import threading
from email.message import Message


class Response:
    def __init__(self, status: int, headers: list[tuple[str, str]], data: bytes):
        self.status_code = status
        self.headers = Message()
        for k, v in headers:
            self.headers[k] = v
        self.data = data

    @property
    def mimetype(self) -> str:
        return (self.headers.get("Content-Type") or "").split(";")[0].strip()

    @property
    def is_json(self) -> bool:
        return self.mimetype == "application/json"

    def get_json(self):
        return jsonlib.loads(self.data) if self.is_json else None

    def get_data(self, as_text: bool = False):
        return self.data.decode() if as_text else self.data

    @property
    def text(self) -> str:
        return self.data.decode()

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass


class HttpClient:
    """``HttpClient(app)`` serves ``app`` on an ephemeral loopback port until :meth:`close`."""

    def __init__(self, app):
        from app.server import Server

        self.server = Server(app, "127.0.0.1", 0)
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def open(self, path: str, method: str = "GET", json=None, data=None, content_type=None, headers=None):
        body = None
        sent = dict(headers or {})
        if json is not None:
            body = jsonlib.dumps(json).encode()
            sent.setdefault("Content-Type", "application/json")
        elif data is not None:
            body = data.encode() if isinstance(data, str) else data
        if content_type is not None:
            sent["Content-Type"] = content_type
        conn = http.client.HTTPConnection("127.0.0.1", self.server.port, timeout=120)
        try:
            conn.request(method, path, body=body, headers=sent)
            response = conn.getresponse()
            return Response(response.status, response.getheaders(), response.read())
        finally:
            conn.close()

    def get(self, path, **kw):
        return self.open(path, "GET", **kw)

    def post(self, path, **kw):
        return self.open(path, "POST", **kw)

    def put(self, path, **kw):
        return self.open(path, "PUT", **kw)

    def delete(self, path, **kw):
        return self.open(path, "DELETE", **kw)

    def close(self) -> None:
        self.server.shutdown()
        self.thread.join(timeout=30)
