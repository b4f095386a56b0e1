"""The job state machine: no dead ends, and a store's history is always a walk along its edges."""

from __future__ import annotations

import tempfile
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from server.jobs.errors import JobConflict
from server.jobs.models import FINAL, JOB_STATES, RESUME_STATE, TRANSITIONS, JobSpec, JobState
from server.jobs.sqlite import SqliteJobStore


def _reachable(start: JobState) -> set[JobState]:
    seen, todo = {start}, [start]
    while todo:
        for nxt in TRANSITIONS[todo.pop()]:
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen


def test_every_state_is_reachable_and_every_open_job_can_still_finish() -> None:
    assert _reachable("queued") == set(JOB_STATES)
    for state in JOB_STATES:
        if state not in FINAL:
            assert {"done", "failed", "cancelled"} <= _reachable(state), state
        else:
            assert TRANSITIONS[state] == frozenset()


def test_a_resumed_job_goes_back_to_a_leg_it_may_take() -> None:
    for state, resume in RESUME_STATE.items():
        assert resume in ("to_pickup", "to_dropoff") and resume in TRANSITIONS[state]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.sampled_from(JOB_STATES), min_size=1, max_size=25))
def test_history_is_a_walk_along_the_edges(wanted: list[JobState]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        store = SqliteJobStore(Path(tmp) / "jobs.sqlite3")
        job, _ = store.create(JobSpec("a", "b"))
        state: JobState = "queued"
        for to in wanted:
            allowed = to in TRANSITIONS[state]
            try:
                job = store.transition(job.id, to)
            except JobConflict:
                assert not allowed
            else:
                assert allowed
                state = to
        history = [h.state for h in store.get(job.id).history]
        store.close()
    assert history[0] == "queued" and history[-1] == state
    for a, b in zip(history, history[1:], strict=False):
        assert b in TRANSITIONS[a]
