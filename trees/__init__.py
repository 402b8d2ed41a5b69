"""Behaviour trees of the IPD: nodes (one class per action or condition) and tree builders."""

TREES_REVISION = 3
"""The revision of what the trees decide. Bumped whenever a change makes the trees decide differently
on the same inputs (new nodes, changed triggers), never for a refactor that keeps every command and
status. Every trace header carries it (``trees_revision``; a trace without it is revision 1), so
``ipd replay`` can tell a behaviour change from a fault (docs/trace_format.md, "Tree revisions").

1. The thesis trees (chapter 4) with the counter and skew guards.
2. Issue 12: the evidence guard and EvidenceAgrees before SUCCESS, wrong-place early failure
   (FlightAhead, LandingEdgeAhead), timeouts from the flight's length, A2's flippers to the stair
   line only once the body lies on it, pitch triggers capped at the inclinometer's range; one
   Timeout decorator (a node of its own in the tree).
3. Physics world (issue 12): a pitch out of the level band counts for FlightAhead/LandingEdgeAhead
   only once it has held ``TILT_HOLD_S`` (the inclinometer reads the specific force); EvidenceAgrees
   waits up to ``settle_s`` after the stop for a level reading held ``TILT_HOLD_S``; climbing, its
   travel bound allows the belts' slip (``CLIMB_SLIP_MAX``).
"""
