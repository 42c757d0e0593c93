"""The access token: every route but the static files asks for it when the app has one.

``latte serve`` gives the app a token when it listens beyond loopback (``--token``,
``LATTE_TOKEN``, or one it makes and prints in the URL to open, as Jupyter does).  The page
is opened once as ``/?token=T``: the answer sets it as an HttpOnly, SameSite=Strict cookie
and sends the browser on to ``/`` (the token leaves the address bar and the history).  API
clients send ``Authorization: Bearer T`` (or the cookie).  A token anywhere else (the query
of an API route) does not count.  A missing or wrong token is a 401 JSON error that names no
recording; tokens are compared in constant time.

Whatever the token, a request must name this server in its ``Host`` (a loopback name, or one
that ``ALLOWED_HOSTS`` lists; ``latte serve --host H`` adds H, and a wildcard bind, which needs
the token, takes any): a page of another site that rebinds its own name to 127.0.0.1 names
itself and gets a 403.  A request that changes something and says it comes from a page of
another origin (``Origin``) is refused too.
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets

from flask import Flask, redirect, request

COOKIE = "latte_token"
OPEN_PATHS = ("/static/", "/vendor/")  # the page's own files: nothing of the recordings


def is_loopback(host: str) -> bool:
    if host in ("localhost", "localhost.localdomain"):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    return secrets.token_urlsafe(24)


def _matches(given: str | None, token: str) -> bool:
    return given is not None and hmac.compare_digest(given.encode(), token.encode())


STATE_CHANGING = ("POST", "PUT", "PATCH", "DELETE")


def _hostname(host: str) -> str:
    """``host[:port]`` (or ``[v6]:port``) without its port, lower case."""
    host = host.strip().lower()
    if host.startswith("["):
        return host[: host.find("]") + 1] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


def init_hosts(app: Flask) -> None:
    """Refuse requests naming another host than this server's, and cross-origin writes (403, JSON)."""
    allowed = app.config.get("ALLOWED_HOSTS") or ()
    if isinstance(allowed, str):
        allowed = (allowed,)
    allowed = {_hostname(h) for h in allowed}

    from urllib.parse import urlsplit

    from app.errors import _reply

    @app.before_request
    def check_host():
        name = _hostname(request.host or "")
        if "*" not in allowed and name not in allowed and not is_loopback(name):
            return _reply(403, "host_not_allowed", f"this server does not answer to the host name {name!r:.80}: "
                                                   "open it by 127.0.0.1 or localhost, or name the host with "
                                                   "latte serve --host")
        origin = request.headers.get("Origin")
        if request.method in STATE_CHANGING and origin not in (None, "null"):
            parts = urlsplit(origin)
            if parts.netloc.lower() != (request.host or "").lower():
                return _reply(403, "cross_origin", "a change from a page of another site is refused "
                                                   f"({origin!r:.80} is not {request.host_url.rstrip('/')!r:.80})")
        return None


def init_app(app: Flask) -> None:
    init_hosts(app)
    token = app.config.get("ACCESS_TOKEN")
    if token is None:
        return
    if not isinstance(token, str) or len(token) < 16:
        raise ValueError("ACCESS_TOKEN must be a string of at least 16 characters")

    from app.errors import _reply

    @app.before_request
    def require_token():
        if request.path.startswith(OPEN_PATHS):
            return None
        header = request.headers.get("Authorization", "")
        bearer = header[7:] if header.startswith("Bearer ") else None
        if _matches(bearer, token) or _matches(request.cookies.get(COOKIE), token):
            return None
        if request.path == "/" and _matches(request.args.get("token"), token):
            response = redirect("/", code=303)
            response.set_cookie(COOKIE, token, httponly=True, samesite="Strict", secure=request.is_secure)
            return response
        return _reply(401, "unauthorized", "this server needs its access token: open the URL `latte serve` "
                                           "printed (it ends in ?token=...), or send Authorization: Bearer <token>")
