"""``GET /api/jobs/<id>``: how far a background job got, and its answer; ``POST .../cancel`` stops it
(it stops between two steps: a frame being saved is saved whole)."""

from __future__ import annotations

from flask import Blueprint, jsonify, request

from app.api.requests import request_user
from app.errors import ApiError
from app.jobs import Job, JobLimit
from app.state import get_state

bp = Blueprint("jobs", __name__, url_prefix="/api/jobs")


def client_key() -> str:
    """Whose job it is: the annotator the request names, else its address."""
    return request_user() or f"@{request.remote_addr}"


def start(kind: str, what: str, total: int, work) -> tuple:
    """Submit ``work(progress, cancelled)`` as the requesting client's job: 202 ``{job}`` (429 at the limit)."""
    try:
        job = get_state().jobs.submit(kind, client_key(), what, total, work)
    except JobLimit as exc:
        raise ApiError(429, "too_many_jobs", str(exc), retry_after=2) from None
    response = jsonify({"job": job.to_json()})
    response.status_code = 202
    response.headers["Location"] = job.to_json()["url"]
    return response


def _job(job_id: str) -> Job:
    job = get_state().jobs.get(job_id)
    if job is None:
        raise ApiError(404, "not_found", "no such job (finished jobs are kept a while, then forgotten)")
    return job


@bp.get("/<job_id>")
def status(job_id: str):
    return jsonify(_job(job_id).to_json())


@bp.post("/<job_id>/cancel")
def cancel(job_id: str):
    job = _job(job_id)
    job.cancel.set()
    return jsonify(job.to_json())
