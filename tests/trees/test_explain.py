"""``ipd.trees.explain.failure_cause``: the node whose failure made the tree fail."""

from __future__ import annotations

from ipd.trees.explain import failure_cause


def _row(i, name, kind, parent, status, feedback=""):
    return {"id": i, "name": name, "type": kind, "parent": parent, "status": status, "feedback": feedback}


def _arbiter(chosen_fails_at: str) -> list[dict]:
    """Root > Parallel(guard, Selector(A1 seq, A2 seq)), protocol 1 chosen, failing where told."""
    return [
        _row(0, "root", "Sequence", None, "FAILURE"),
        _row(1, "task", "Parallel", 0, "FAILURE"),
        _row(2, "guard", "SkewGuard", 1, "INVALID" if chosen_fails_at != "guard" else "FAILURE", "skew 20"),
        _row(3, "arbiter", "Selector", 1, "FAILURE" if chosen_fails_at != "guard" else "INVALID"),
        _row(4, "A1", "Sequence", 3, "FAILURE" if chosen_fails_at != "guard" else "INVALID"),
        _row(5, "A1 protocol 1?", "IsProtocol", 4, "SUCCESS", "arbiter chose 1"),
        _row(6, "A1 flight ahead", "FlightAhead", 4, "FAILURE" if chosen_fails_at == "leaf" else "SUCCESS",
             "wrong place"),
        _row(7, "A1 within 20 s", "Timeout", 4, "FAILURE" if chosen_fails_at == "timeout" else "INVALID",
             "timed out after 20 s"),
        _row(8, "A1 wait", "WaitForSteps", 7, "INVALID"),
        _row(9, "A2", "Sequence", 3, "FAILURE" if chosen_fails_at != "guard" else "INVALID"),
        _row(10, "A2 protocol 2?", "IsProtocol", 9, "FAILURE" if chosen_fails_at != "guard" else "INVALID",
             "arbiter chose 1"),
        _row(11, "A2 drive", "Drive", 9, "INVALID"),
    ]  # fmt: skip


def test_the_cause_is_in_the_protocol_the_arbiter_chose_not_the_one_it_skipped():
    assert failure_cause(_arbiter("leaf"))["name"] == "A1 flight ahead"


def test_a_timeout_that_fails_is_the_cause_not_its_halted_child():
    assert failure_cause(_arbiter("timeout"))["name"] == "A1 within 20 s"


def test_a_guard_beside_the_arbiter_is_the_cause_when_it_fails():
    assert failure_cause(_arbiter("guard"))["name"] == "guard"


def test_no_cause_when_the_root_did_not_fail():
    rows = _arbiter("leaf")
    rows[0] = {**rows[0], "status": "RUNNING"}
    assert failure_cause(rows) is None
    assert failure_cause([]) is None


def test_when_every_option_was_skipped_the_last_one_says_why():
    rows = [
        _row(0, "arbiter", "Selector", None, "FAILURE"),
        _row(1, "A1", "Sequence", 0, "FAILURE"),
        _row(2, "A1 protocol 1?", "IsProtocol", 1, "FAILURE", "arbiter chose 3"),
        _row(3, "A2", "Sequence", 0, "FAILURE"),
        _row(4, "A2 protocol 2?", "IsProtocol", 3, "FAILURE", "arbiter chose 3"),
    ]
    assert failure_cause(rows)["name"] == "A2 protocol 2?"
