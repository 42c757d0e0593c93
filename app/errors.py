"""Every error leaves the API as JSON ``{error, detail}`` with its status, decided here only."""

from __future__ import annotations

from flask import Flask, jsonify
from werkzeug.exceptions import HTTPException

from latte.annotation import ValidationError
from latte.calibration import CalibrationError
from latte.dataset import DatasetError, UnknownIdError
from latte.exchange import ExchangeError
from latte.oneclick import NoObjectError
from latte.point_labels import PointLabelError
from latte.store import ConflictError, CorruptAnnotationError, UnknownRevisionError
from latte.tracking.edits import TrackEditError
from latte.tracking.sequence import NothingToTrack
from latte.world import WorldError


class ApiError(Exception):
    """An error a view raises on purpose: status, short code, readable detail."""

    def __init__(self, status: int, error: str, detail: str, **extra):
        super().__init__(detail)
        self.status, self.error, self.detail, self.extra = status, error, detail, extra


# Library errors and what they mean to a client.
STATUS: dict[type[Exception], tuple[int, str]] = {
    ValidationError: (400, "bad_request"),
    ExchangeError: (400, "bad_request"),
    PointLabelError: (400, "bad_request"),
    UnknownIdError: (404, "not_found"),
    UnknownRevisionError: (404, "not_found"),
    ConflictError: (409, "conflict"),
    NoObjectError: (422, "no_object"),
    NothingToTrack: (422, "nothing_to_track"),
    WorldError: (422, "no_world"),
    TrackEditError: (422, "cannot_edit_track"),
    DatasetError: (422, "unreadable_frame"),
    CalibrationError: (422, "no_calibration"),
    CorruptAnnotationError: (500, "corrupt_annotation"),
}


def describe(exc: Exception) -> tuple[str, str]:
    """``(error, detail)`` of a library error as the API names it; ``internal_error`` for anything else."""
    for kind, (_, error) in STATUS.items():
        if isinstance(exc, kind):
            return error, str(exc)
    return "internal_error", "the server failed on this job; its log says why"


def _reply(status: int, error: str, detail: str, **extra):
    response = jsonify({"error": error, "detail": detail, **extra})
    response.status_code = status
    return response


def init_app(app: Flask) -> None:
    @app.errorhandler(ApiError)
    def api_error(exc: ApiError):
        return _reply(exc.status, exc.error, exc.detail, **exc.extra)

    def library_error(exc: Exception):
        status, error = next(v for t, v in STATUS.items() if isinstance(exc, t))
        extra = {"revision": exc.current} if isinstance(exc, ConflictError) else {}
        return _reply(status, error, str(exc), **extra)

    for exc_type in STATUS:
        app.register_error_handler(exc_type, library_error)

    @app.errorhandler(HTTPException)
    def http_error(exc: HTTPException):
        name = (exc.name or "error").lower().replace(" ", "_")
        return _reply(exc.code or 500, name, exc.description or "")

    @app.errorhandler(Exception)
    def unexpected(exc: Exception):  # a bug: logged with its traceback, answered without it
        app.logger.exception("unhandled error")
        return _reply(500, "internal_error", "the server failed on this request; its log says why")

    @app.after_request
    def headers(response):
        response.headers.setdefault("X-Content-Type-Options", "nosniff")
        response.headers.setdefault("Referrer-Policy", "same-origin")
        response.headers.setdefault("X-Frame-Options", "DENY")
        return response
