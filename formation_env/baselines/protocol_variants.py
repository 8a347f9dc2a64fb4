"""The switching protocol's variants: their names, and what each does and guarantees.

A variant (``ProtocolConfig.variant``, the scripted policy's name) decides how
the robots of Algorithm 7 (:mod:`formation_env.baselines.protocol`) agree on
a switch: by timers or by acknowledgements, from every robot's own table or
from one coordinator's. The specification is kept here, with the names, apart
from the code that runs every variant
(:class:`~formation_env.baselines.protocol.SwitchingProtocol`,
:class:`~formation_env.baselines.robot_protocol.RobotProtocol`);
:mod:`~formation_env.baselines.protocol` and
:mod:`~formation_env.baselines.messages` re-export :data:`VARIANTS`,
:mod:`~formation_env.baselines.robot_protocol` :data:`TIMEOUT_VARIANTS`.

* ``static``: as ``dynamic`` but the table never changes, so every switch
  regenerates the same graph (the thesis's static condition, Section 5.2):
  a robot that keeps losing its target keeps stopping the team.
* ``dynamic``: the thesis's timeout synchronisation: a robot recomputes
  ``timeout`` steps after its timer started. Nothing is acknowledged, so under
  message loss robots that missed a "wait" compute from different ``R`` and
  may end with different graphs, and the env's combined assignment may hold a
  cycle. This is measured (:class:`ProtocolStats`), not prevented.
* ``dynamic-diagnose``: ``dynamic`` with failure diagnosis (thesis Chapter 6,
  :mod:`~formation_env.baselines.diagnosis`): a robot whose loss shows a
  cause (a stuck pan, a marker colour it cannot see) reports with its loss
  every edge the cause rules out, and whoever records the loss sets those
  entries to 1, not only the lost edge's.
* ``dynamic-ack``: every "wait" is acknowledged and retransmitted every
  ``retransmit`` steps to the robots that have not acknowledged it. The
  acknowledgement carries the receiver's own lost edge of that epoch: a robot
  that heard any "wait" is stopped and declares nothing more, so once an
  initiator holds every acknowledgement it knows the final ``R``, and so does
  every other initiator. The initiator with the smallest id commits it (a
  retransmitted COMMIT); every robot recomputes on it from identical tables and
  graphs, so all graphs agree. Affected robots then take their new edges
  nearest-the-leader first (each waits for an APPLIED from its new target when
  that target is affected too), so no mixture of old and new edges ever holds a
  cycle; a robot still taking its edge does not acknowledge the next "wait",
  so the next switch starts from a settled graph. Guarantee: at any loss below
  100% no disagreement and no cycle, unless some robot never answers (a
  ``mute`` fault): after ``give_up`` steps an initiator proceeds without the
  silent robots, and after ``2 * give_up`` steps without a commit a waiting
  robot resumes unchanged. These are the only ways it can disagree.
  A loss a robot sees while it waits (the switch's ``R`` is already final)
  is declared as soon as it moves again, if it still follows that edge, so
  the tables learn of every loss (losses are judged before the step's
  messages move a robot on, on the edge it held when it was observed).
* ``centralized``: one ``coordinator`` (default: the leader at reset) collects
  "wait" messages (retransmitted to it until it acknowledges) for ``timeout``
  steps after the first, computes the new graph from its own table and
  broadcasts it whole (with its table), retransmitted until every robot
  acknowledges holding its edge; the others adopt it as it is, taking their
  edges in the same order as ``dynamic-ack``, and the coordinator publishes
  no next graph before the last one is held by all. Every robot ends with the
  coordinator's graph (a robot that missed the "wait" keeps moving until the
  graph reaches it; the switch settles once every robot acknowledged it, or
  after ``give_up`` steps, the only way it can disagree); a muted coordinator
  leaves the team waiting ``2 * give_up`` steps. As in ``dynamic-ack``, a
  loss seen while waiting is declared once the robot moves again.

Epochs: ``dynamic-ack`` and ``centralized`` tag messages with the sender's
epoch; copies from an earlier epoch are acknowledged (so the sender stops
retransmitting) and otherwise ignored, copies from a later one are left for
retransmission. The timeout variants send every message once, and as
``timeout`` exceeds the latency no copy outlives the switch it belongs to.

Example:
    >>> [v for v in VARIANTS if v not in TIMEOUT_VARIANTS]
    ['dynamic-ack', 'centralized']
"""

from __future__ import annotations

__all__ = ["TIMEOUT_VARIANTS", "VARIANTS"]

VARIANTS: tuple[str, ...] = ("static", "dynamic", "dynamic-diagnose", "dynamic-ack", "centralized")
"""Protocol variants (see the module docstring)."""

TIMEOUT_VARIANTS = ("static", "dynamic", "dynamic-diagnose")
"""Variants synchronised by timers (Algorithm 7), not by acknowledgements."""
_ORDERED_VARIANTS = ("dynamic-ack", "centralized")
