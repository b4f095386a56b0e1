"""The jobs' own errors (mapped to HTTP statuses in ``server.api.errors`` with the rest)."""

from __future__ import annotations

from core.errors import CargaError


class InvalidJob(CargaError, ValueError):
    """A job request names an unknown station, an overweight payload or the same station twice."""


class JobNotFound(CargaError, LookupError):
    """No job has this id."""


class JobConflict(CargaError, RuntimeError):
    """The job's state does not allow this (e.g. cancelling a job that is done)."""


class LeaseLost(JobConflict):
    """This console no longer holds the job's lease: another console took the job over."""


class LeaseHeld(JobConflict):
    """Another running console holds the job's lease, which has not expired."""


class JobStoreUnavailable(CargaError, ConnectionError):
    """The jobs database cannot be reached or refused the operation."""


class InvalidWebhook(CargaError, ValueError):
    """The jobs webhook is misconfigured (not an http(s) URL, no attempts)."""
