"""What a robot skill returns (`sim.skills.Robot`): `SkillResult`, and its cause as a kind."""

from __future__ import annotations

from dataclasses import dataclass

# SkillResult.cause: why a skill did not do what was asked, as a kind.
UNKNOWN = "unknown"  # no such object
REFUSED = "refused"  # it cannot be done at all (too flat, nothing holds a ball, not holding)
UNREACHABLE = "unreachable"  # IK finds no pose
BLOCKED = "blocked"  # something is in the way (blocked_by names it, when an object)
SLIPPED = "slipped"  # the object did not come along in the fingers
FELL = "fell"  # the object did not stay where it was put (on the table, the floor, over)
KNOCKED = "knocked"  # the skill would move other objects (knocked names them)
ASKEW = "askew"  # the object was picked but hangs far from upright in the fingers


@dataclass(frozen=True)
class SkillResult:
    """What a skill did: ok, the grasp used (pick only), why it failed (a clause for people that
    names other objects by colour and category, and the acted-on object "it"), the object it
    acted on; the cause as a kind (UNKNOWN, REFUSED, UNREACHABLE, BLOCKED, SLIPPED, FELL,
    KNOCKED, ASKEW), the scene id of the object in the way, those of other objects it moved by
    more than `sim.skills.KNOCK_SHIFT` (a successful skill may have nudged some), and the plans
    rehearsed."""

    ok: bool
    grasp: str | None = None
    reason: str | None = None
    object_id: int | None = None
    cause: str | None = None
    blocked_by: int | None = None
    knocked: tuple[int, ...] = ()
    rehearsals: int = 0
