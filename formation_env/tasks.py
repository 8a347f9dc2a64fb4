"""A named suite of target-reassignment tasks on which the obvious heuristics are not the answer.

On the diamond with bursty detection the nearest target is also the best one,
so a learned reassignment that matches the ``nearest`` heuristic has learned
nothing a line of code could not do. Each task here fixes a scenario, a
course, a noise model, a fault schedule and a channel so that some
information the heuristics ignore decides which target to follow; its
``why`` says which. ``formation-env tasks`` lists them and
``formation-env leaderboard`` scores policies on them
(:mod:`formation_env.evaluation.leaderboard`).

==================  ============================================================
``bursty-far``      The training setting so far: the diamond on the straight
                    6 m course, ``blob-bursts`` noise, big loss after 4 frames.
``stuck-pan``       The thesis's stuck pan: Shayke's head stops at 30 degrees
                    after 1 s, where only Ubu stays in view.
``colour-blind``    Shayke's head goes blind to red after 1 s, and its two
                    nearest targets (Ubu, Poli) wear red: only far Gavri stays.
``pillars``         The diamond threads a field of pillars that hide one target
                    or another for a while.
``lossy-channel``   Half the messages are lost on the ``turns`` course: a
                    protocol that waits for messages pays for every switch.
==================  ============================================================
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from formation_env.errors import ScenarioError
from formation_env.presets import preset
from formation_env.scenario import Scenario
from formation_env.world.config import ChannelConfig, Fault

__all__ = ["TASKS", "Task", "task", "task_names"]


@dataclass(frozen=True)
class Task:
    """One reassignment task: everything about an episode but the policy and the seed.

    Attributes:
        name: Its name on the command line.
        title: One line on what happens.
        why: Why a learned choice could beat the heuristics: the information
            that ``nearest`` and ``cost`` (geometry and the cost tables) ignore.
        scenario: Preset name the task starts from.
        course: Course name.
        noise: Detection-noise model name (:data:`~formation_env.world.noise.NOISE_MODELS`).
        faults: Scheduled faults, in the syntax of
            :meth:`~formation_env.world.fault_config.Fault.from_spec`.
        message_loss: Probability that one receiver misses one message.
        big_loss: Consecutive lost frames that declare a target lost.
        markers: ``(robot, colour)`` markers put on the preset's robots.
        max_cycles: Steps before an episode is truncated.
    """

    name: str
    title: str
    why: str
    scenario: str = "aibo-diamond"
    course: str = "straight-6m"
    noise: str = "blob-bursts"
    faults: tuple[str, ...] = ()
    message_loss: float = 0.0
    big_loss: int = 11
    markers: tuple[tuple[str, str], ...] = ()
    max_cycles: int = 3000

    def build_scenario(self) -> Scenario:
        """The task's scenario: the preset with the task's markers."""
        base = preset(self.scenario)
        if not self.markers:
            return base
        colours = dict(self.markers)
        robots = tuple(
            dataclasses.replace(r, marker=colours.get(r.name, r.marker))
            for r in base.formation.robots
        )
        formation = dataclasses.replace(base.formation, robots=robots)
        return dataclasses.replace(base, name=f"{base.name}+{self.name}", formation=formation)

    def env_options(self) -> dict[str, Any]:
        """Keyword arguments of :func:`formation_env.parallel_env` besides the scenario and course.

        The big-loss threshold and the noise model are left to the caller,
        which passes them the way its runner takes them.
        """
        return {
            "faults": [Fault.from_spec(f) for f in self.faults],
            "channel": ChannelConfig(loss=self.message_loss),
        }

    def describe(self) -> dict[str, Any]:
        """The task as plain JSON values (what ``formation-env tasks --json`` prints)."""
        return dataclasses.asdict(self) | {
            "faults": list(self.faults),
            "markers": dict(self.markers),
        }


TASKS: dict[str, Task] = {
    task.name: task
    for task in (
        Task(
            "bursty-far",
            "the diamond on the straight course; Shayke's far target is lost in bursts",
            "The nearest target is also the most reliable here, so `nearest` is hard to "
            "beat: the control task, where a learned choice should at best tie.",
            big_loss=4,
        ),
        Task(
            "stuck-pan",
            "Shayke's head stops at 30 degrees after 1 s; only Ubu stays in view",
            "`nearest` and `cost` judge targets by geometry and the tables, which still say "
            "Gavri and Poli can be seen; only the losses since the fault (and the pan that "
            "no longer follows its command) tell that they cannot.",
            faults=("stuck-pan:Shayke:30@1",),
        ),
        Task(
            "colour-blind",
            "Shayke's head goes blind to red after 1 s; its nearest targets Ubu and Poli wear red",
            "The nearest targets are the ones it cannot see: only the marker colours and the "
            "losses per colour show that the far target Gavri (orange) is the one to follow.",
            faults=("colour-blind:Shayke:red@1",),
            markers=(("Ubu", "red"), ("Poli", "red")),
        ),
        Task(
            "pillars",
            "the diamond threads a field of pillars that hide one target or another",
            "A pillar hides the nearest target for a while and then clears: the recent "
            "visibility of each target says which to follow; geometry alone does not.",
            course="pillars",
        ),
        Task(
            "lossy-channel",
            "half the messages are lost on the turns course",
            "The scripted protocols wait for messages that may not come, so a switch costs "
            "them time. The choosers and a learned policy decide centrally and at once, so the "
            "loss does not reach them: here they measure what the channel costs the protocols, "
            "and a learned choice can at best tie with `nearest`.",
            course="turns",
            message_loss=0.5,
        ),
    )
}
"""Every task by name, in the order ``all`` runs them."""


def task_names(spec: str) -> list[str]:
    """The tasks a comma-separated ``spec`` names (``all``: every task), in order.

    Raises:
        ScenarioError: An unknown task name (field ``tasks``).
    """
    names = list(TASKS) if spec.strip() == "all" else [s.strip() for s in spec.split(",")]
    names = [n for n in names if n]
    if not names:
        raise ScenarioError("tasks", "names no task")
    for name in names:
        task(name)
    return names


def task(name: str) -> Task:
    """The task called ``name``.

    Raises:
        ScenarioError: No such task (field ``tasks``).
    """
    if name not in TASKS:
        raise ScenarioError("tasks", f"expected one of {', '.join(TASKS)} or all, got {name!r}")
    return TASKS[name]
