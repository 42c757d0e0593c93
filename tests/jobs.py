"""Waiting for a background job the way the page does (``GET /api/jobs/<id>`` until it ends)."""

from __future__ import annotations

import time


def finished(client, reply, timeout: float = 300.0) -> dict:
    """The job a 202 ``reply`` started, read until it is no longer running."""
    assert reply.status_code == 202, (reply.status_code, reply.get_json())
    job = reply.get_json()["job"]
    assert reply.headers["Location"] == job["url"]
    deadline = time.monotonic() + timeout
    while job["state"] == "running":
        assert time.monotonic() < deadline, f"job {job['what']} still running after {timeout} s"
        time.sleep(0.05)
        job = client.get(job["url"]).get_json()
    return job


def result(client, reply, timeout: float = 300.0) -> dict:
    """The result of a job that must end done."""
    job = finished(client, reply, timeout)
    assert job["state"] == "done", job
    return job["result"]
