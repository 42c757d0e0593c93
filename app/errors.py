"""Every error leaves the API as JSON ``{error, detail}`` with its status, decided here only."""

from __future__ import annotations

from flask import Flask, jsonify
from werkzeug.exceptions import HTTPException

from latte.annotation import ValidationError
from latte.calibration import CalibrationError
from latte.dataset import DatasetError, UnknownIdError
from latte.oneclick import NoObjectError
from latte.store import ConflictError, CorruptAnnotationError


class ApiError(Exception):
    """An error a view raises on purpose: status, short code, readable detail."""

    def __init__(self, status: int, error: str, detail: str):
        super().__init__(detail)
        self.status, self.error, self.detail = status, error, detail


def _reply(status: int, error: str, detail: str, **extra):
    response = jsonify({"error": error, "detail": detail, **extra})
    response.status_code = status
    return response


def init_app(app: Flask) -> None:
    @app.errorhandler(ApiError)
    def api_error(exc: ApiError):
        return _reply(exc.status, exc.error, exc.detail)

    @app.errorhandler(ValidationError)
    def bad_input(exc: ValidationError):
        return _reply(400, "bad_request", str(exc))

    @app.errorhandler(UnknownIdError)
    def unknown_id(exc: UnknownIdError):
        return _reply(404, "not_found", str(exc))

    @app.errorhandler(ConflictError)
    def conflict(exc: ConflictError):
        return _reply(409, "conflict", str(exc), revision=exc.current)

    @app.errorhandler(NoObjectError)
    def no_object(exc: NoObjectError):
        return _reply(422, "no_object", str(exc))

    @app.errorhandler(DatasetError)
    def bad_data(exc: DatasetError):
        return _reply(422, "unreadable_frame", str(exc))

    @app.errorhandler(CalibrationError)
    def bad_calibration(exc: CalibrationError):
        return _reply(422, "no_calibration", str(exc))

    @app.errorhandler(CorruptAnnotationError)
    def corrupt(exc: CorruptAnnotationError):
        return _reply(500, "corrupt_annotation", str(exc))

    @app.errorhandler(HTTPException)
    def http_error(exc: HTTPException):
        name = (exc.name or "error").lower().replace(" ", "_")
        return _reply(exc.code or 500, name, exc.description or "")
