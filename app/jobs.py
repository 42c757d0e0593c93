"""Long work off the request threads: a job runs in a thread of its own, says how far it got,
can be cancelled, and each client runs one at a time (so a client cannot hold every thread).

A route that starts one answers 202 ``{job}`` with ``Location: /api/jobs/<id>``; the client
reads ``GET /api/jobs/<id>`` until its ``state`` is ``done`` (``result`` holds the answer),
``failed`` (``error``, ``detail``) or ``cancelled``.  Ids are random; finished jobs are kept a
while for their clients to read, the oldest forgotten first.
"""

from __future__ import annotations

import logging
import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

LOG = logging.getLogger(__name__)
FINISHED = ("done", "failed", "cancelled")


class JobLimit(RuntimeError):
    """The client (or the server as a whole) already runs as many jobs as it may."""


@dataclass
class Job:
    id: str
    kind: str
    client: str
    what: str
    state: str = "running"
    done: int = 0
    total: int = 0
    result: Any = None
    error: str | None = None
    detail: str | None = None
    started: float = field(default_factory=time.time)
    cancel: threading.Event = field(default_factory=threading.Event)

    def to_json(self) -> dict:
        out = {"id": self.id, "kind": self.kind, "what": self.what, "state": self.state, "done": self.done,
               "total": self.total, "url": f"/api/jobs/{self.id}"}
        if self.state in ("done", "cancelled"):
            out["result"] = self.result  # a cancelled job's: what it did before it stopped
        if self.state == "failed":
            out["error"], out["detail"] = self.error, self.detail
        return out


class Jobs:
    """The server's background jobs: at most ``per_client`` running for a client, ``total`` in all."""

    def __init__(self, per_client: int = 1, total: int = 4, keep: int = 100,
                 describe_error: Callable[[Exception], tuple[str, str]] | None = None):
        self.per_client, self.total, self.keep = per_client, total, keep
        self.describe_error = describe_error or (lambda exc: ("internal_error", "the job failed; the log says why"))
        self.lock = threading.Lock()
        self.jobs: OrderedDict[str, Job] = OrderedDict()

    def submit(self, kind: str, client: str, what: str, total: int,
               work: Callable[[Callable[[int, int], None], Callable[[], bool]], Any]) -> Job:
        """Run ``work(progress, cancelled)`` in a thread; its return value is the job's result."""
        with self.lock:
            running = [j for j in self.jobs.values() if j.state == "running"]
            mine = [j for j in running if j.client == client]
            if len(mine) >= self.per_client:
                raise JobLimit(f"a job of yours is still running ({mine[0].what}, {mine[0].done} of "
                               f"{mine[0].total}): wait for it or cancel it ({mine[0].to_json()['url']})")
            if len(running) >= self.total:
                raise JobLimit(f"the server runs {len(running)} jobs already: try again when one ends")
            job = Job(uuid.uuid4().hex, kind, client, what, total=total)
            self.jobs[job.id] = job
            self._forget_old()

        def progress(done: int, total: int) -> None:
            job.done, job.total = done, total

        def run() -> None:
            try:
                result = work(progress, job.cancel.is_set)
            except Exception as exc:  # noqa: BLE001 - the job's reader learns it
                job.error, job.detail = self.describe_error(exc)
                if job.error == "internal_error":
                    LOG.exception("job %s (%s) failed", job.id, what)
                job.state = "failed"
                return
            job.result = result
            job.state = "cancelled" if job.cancel.is_set() else "done"

        threading.Thread(target=run, name=f"job-{kind}-{job.id[:8]}", daemon=True).start()
        return job

    def get(self, job_id: str) -> Job | None:
        with self.lock:
            return self.jobs.get(job_id)

    def _forget_old(self) -> None:
        finished = [k for k, j in self.jobs.items() if j.state in FINISHED]
        for key in finished[: max(0, len(self.jobs) - self.keep)]:
            del self.jobs[key]
