"""Learned target reassignment as Gymnasium and PettingZoo environments.

:class:`TargetReassignmentEnv` (``formation_env/TargetReassignment-v0``) is
the centralised, single-agent view: one step is one decision, for whichever
robot needs a new target (see :mod:`~formation_env.wrappers.reassignment` for
decision points, slots, features and the reward). Its ``action_masks()`` is
what sb3-contrib's ``MaskablePPO`` reads.

:class:`ParallelTargetReassignmentEnv` is the decentralised PettingZoo view:
every robot is an agent with the same spaces (parameter sharing works); at
each step the robots with a pending decision choose their own target and the
others can only ``keep`` (the last action). Observations follow PettingZoo's
masking convention, ``{"observation": ..., "action_mask": ...}``; the team's
reward goes to every agent.

>>> env = TargetReassignmentEnv("aibo-diamond", max_cycles=600)
>>> obs, info = env.reset(seed=0)
>>> obs.shape == env.observation_space.shape, int(env.action_masks().sum()) >= 1
(True, True)
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo import ParallelEnv

from formation_env.errors import ScenarioError
from formation_env.wrappers.reassignment import Reassignment, as_slot

__all__ = ["RENDER_MODES", "ParallelTargetReassignmentEnv", "TargetReassignmentEnv"]

_MAX_EMPTY_EPISODES = 20

RENDER_MODES: tuple[str, ...] = ("human", "rgb_array")
"""Render modes of both wrappers: those of the underlying ``formation_v0`` env, which draws."""

# gymnasium.Env declares ``metadata`` an instance attribute (so no ClassVar).
_METADATA: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 10}


def step_info(process: Any) -> dict[str, Any]:
    """The ``info`` of a decision step: counts, the next deciding robot, the metrics at the end.

    ``process`` is a :class:`Reassignment` or a batched team
    (:class:`~formation_env.wrappers.batch_reassignment.TeamDecisions`).
    """
    info: dict[str, Any] = {
        "env_steps": process.steps,
        "decisions": process.decisions,
        "switches": process.switches,
    }
    if process.pending:
        info["robot"] = process.names[process.robot]
        info["periodic"] = process.pending[0][1]
    if process.done:
        info["metrics"] = process.metrics()
        info["finished"] = process.finished
    return info


class TargetReassignmentEnv(gymnasium.Env[npt.NDArray[np.float32], np.int64]):
    """Choose the new ``(target, sensor)`` of the robot that lost its target (single agent).

    Args:
        scenario: Preset name, scenario file or Scenario.
        course: Course name (``None``: the scenario's).
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``: :meth:`render`
            draws the underlying ``formation_v0`` env in that mode.
        invalid_action: ``"raise"`` (a masked action is an error naming it) or
            ``"keep"`` (it keeps the current edge, ``info["invalid"]``), for
            learners and checkers that do not mask (plain PPO; the ``check_env`` of
            Gymnasium and of SB3, which step with unmasked samples).
        **options: Options of :class:`~formation_env.wrappers.reassignment.Reassignment`
            (``big_loss``, ``noise``, ``decision_interval``, ``max_cycles``, reward
            weights, and options of ``formation_v0``).

    An episode is one run of the course; the reward of the env steps before
    the first decision point is paid with the first step's, so an episode's
    return is the reward of all its env steps. When a run ends before its first
    decision point (nothing to decide), ``reset`` starts the next run with a
    seed drawn from the env's generator, up to 20 times.
    """

    metadata = _METADATA

    def __init__(
        self,
        scenario: Any = "aibo-diamond",
        course: Any = None,
        render_mode: str | None = None,
        invalid_action: str = "raise",
        **options: Any,
    ) -> None:
        self.invalid_action = invalid_action
        self.render_mode = render_mode
        self.process = _process(scenario, course, render_mode, invalid_action, options)
        self._carry = 0.0
        p = self.process
        self.action_space = spaces.Discrete(p.num_slots)
        self.observation_space = spaces.Box(-np.inf, np.inf, (p.observation_size,), np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Start a run of the course and return the first decision's observation."""
        super().reset(seed=seed)
        p = self.process
        run_seed = seed
        for _ in range(_MAX_EMPTY_EPISODES):
            if run_seed is None:
                run_seed = int(self.np_random.integers(2**31))
            self._carry = p.reset(run_seed)
            if p.pending:
                return p.observation(), step_info(p)
            run_seed = int(self.np_random.integers(2**31))
        raise ScenarioError(
            "reset", f"{_MAX_EMPTY_EPISODES} runs in a row had no decision point; raise the noise"
        )

    def step(
        self, action: Any
    ) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Apply the choice, run the team to the next decision point; reward accrued on the way."""
        p = self.process
        if p.done:
            raise ScenarioError("step", "the episode is over; call reset()")
        invalid = False
        if self.invalid_action == "keep":
            index = as_slot(action)
            slot = -1 if index is None else index
            invalid = not 0 <= slot < p.num_slots or not bool(p.mask()[slot])
            action = p.keep if invalid else slot
        p.apply(action)
        reward = self._carry + (0.0 if p.pending else p.advance())
        self._carry = 0.0
        obs = p.observation() if p.pending else np.zeros(p.observation_size, np.float32)
        info = step_info(p)
        if invalid:
            info["invalid"] = True
        return obs, float(reward), p.finished, p.truncated, info

    def render(self) -> Any:
        """The underlying env's frame (an RGB array in ``"rgb_array"`` mode), else ``None``."""
        return self.process.env.render() if self.render_mode is not None else None

    def action_masks(self) -> npt.NDArray[np.bool_]:
        """Legal actions now (all ``False`` but ``keep`` after the episode)."""
        p = self.process
        if not p.pending:
            out = np.zeros(p.num_slots, dtype=bool)
            out[p.keep] = True
            return out
        return p.mask()


class ParallelTargetReassignmentEnv(ParallelEnv[str, dict[str, np.ndarray], np.int64]):
    """Every robot chooses its own target at its decision points (PettingZoo parallel API).

    Args:
        scenario: Preset name, scenario file or Scenario.
        course: Course name (``None``: the scenario's).
        invalid_action: ``"raise"`` (a masked action is an error naming it) or
            ``"keep"`` (it keeps the current edge and counts in
            ``infos[agent]["invalid"]``), for learners that cannot mask.
        only_deciding: ``False`` (default): every step observes every robot
            and wants an action from each, the non-deciding ones' being
            ``keep``. ``True``: a step observes, and wants actions from, only
            the robots with a pending decision (RLlib's ``MultiAgentEnv``
            allows agents absent from a step), so a learner's samples are
            all real choices rather than mostly forced ``keep``s; see below.
        auto_keep: With ``only_deciding``: a pending decision whose mask
            allows only ``keep`` is applied (``keep``) without asking, so no
            step observes a robot that has nothing to choose (those
            decisions still count in ``decisions``).
        **options: As :class:`TargetReassignmentEnv`.

    When several robots decide in one step their choices are applied in id
    order, each checked against the graph the earlier ones left; a choice
    that an earlier one made illegal keeps the current edge (``conflict``).

    With ``only_deciding``, an agent's reward is the team's reward accrued
    from its decision to its next one, paid with its next observation: the
    return of its own choice, as in :class:`TargetReassignmentEnv`, whatever
    the others did in between (the team's reward before an agent's first
    decision is paid to no one). When the episode ends, every agent that has
    decided in it gets a last observation (only ``keep`` allowed) and the
    reward owed to it; ``terminations``, ``truncations`` and ``infos`` then
    name every agent. ``self.agents`` stays the live agents;
    :attr:`acting` are those the last step observed.
    """

    metadata: ClassVar[dict[str, Any]] = {**_METADATA, "name": "target_reassignment_v0"}

    def __init__(
        self,
        scenario: Any = "aibo-diamond",
        course: Any = None,
        render_mode: str | None = None,
        invalid_action: str = "raise",
        only_deciding: bool = False,
        auto_keep: bool = False,
        **options: Any,
    ) -> None:
        if not isinstance(only_deciding, bool):
            raise ScenarioError("only_deciding", f"expected True or False, got {only_deciding!r}")
        if not isinstance(auto_keep, bool):
            raise ScenarioError("auto_keep", f"expected True or False, got {auto_keep!r}")
        if auto_keep and not only_deciding:
            raise ScenarioError("auto_keep", "needs only_deciding=True")
        self.invalid_action = invalid_action
        self.only_deciding = only_deciding
        self.auto_keep = auto_keep
        self.process = _process(scenario, course, render_mode, invalid_action, options)
        self._carry = 0.0
        self._owed: dict[str, float] = {}
        self.acting: list[str] = []
        p = self.process
        self.possible_agents = list(p.names)
        self.agents: list[str] = []
        self.render_mode = render_mode
        box = spaces.Box(-np.inf, np.inf, (p.observation_size,), np.float32)
        mask = spaces.Box(0, 1, (p.num_slots,), np.int8)
        self.observation_spaces = {
            a: spaces.Dict({"observation": box, "action_mask": mask}) for a in self.possible_agents
        }
        self.action_spaces: dict[str, spaces.Space[Any]] = {
            a: spaces.Discrete(p.num_slots) for a in self.possible_agents
        }
        self._rng = np.random.default_rng()

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The same for every agent."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        """The same for every agent."""
        return self.action_spaces[agent]

    def _deciding(self) -> set[int]:
        return {v for v, _ in self.process.pending}

    def _observe(self, only: set[str] | None = None) -> dict[str, dict[str, np.ndarray]]:
        """The observations of every agent, or of the agents ``only``."""
        p = self.process
        deciding = self._deciding()
        out: dict[str, dict[str, np.ndarray]] = {}
        for v, agent in enumerate(self.possible_agents):
            if only is not None and agent not in only:
                continue
            mask = np.zeros(p.num_slots, dtype=np.int8)
            mask[p.keep] = 1
            if v in deciding:
                mask = p.mask(v).astype(np.int8)
            out[agent] = {"observation": p.observation(v), "action_mask": mask}
        return out

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, Any]]]:
        """Start a run and return every agent's observation at the first decision point."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        p = self.process
        run_seed = seed
        for _ in range(_MAX_EMPTY_EPISODES):
            if run_seed is None:
                run_seed = int(self._rng.integers(2**31))
            self._carry = p.reset(run_seed)
            if self.auto_keep:
                self._carry += self._keep_forced()
            if p.pending:
                break
            run_seed = int(self._rng.integers(2**31))
        else:
            raise ScenarioError(
                "reset",
                f"{_MAX_EMPTY_EPISODES} runs in a row had no decision point; raise the noise",
            )
        self.agents = list(self.possible_agents)
        info = step_info(p)
        if self.only_deciding:
            self._owed = {}
            self.acting = [self.possible_agents[v] for v in sorted(self._deciding())]
            return self._observe(set(self.acting)), {a: dict(info) for a in self.acting}
        self.acting = list(self.agents)
        return self._observe(), {a: dict(info) for a in self.agents}

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, dict[str, np.ndarray]],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Apply the deciding robots' choices and run to the next decision point."""
        p = self.process
        if not self.agents:
            raise ScenarioError("step", "the episode is over; call reset()")
        missing = [a for a in self.acting if a not in actions]
        if missing:
            raise ScenarioError("actions", f"missing an action for {missing[0]!r}")
        if self.only_deciding:  # the agents not asked keep their edge
            actions = {**dict.fromkeys(self.agents, p.keep), **actions}
        deciding = sorted(self._deciding())
        flags: dict[str, dict[str, bool]] = {a: {} for a in self.agents}
        masks = {v: p.mask(v) for v in deciding}
        for v, agent in enumerate(self.possible_agents):
            action = actions[agent]
            allowed = masks[v] if v in masks else _only_keep(p.num_slots, p.keep)
            index = as_slot(action)
            slot = -1 if index is None else index
            if not 0 <= slot < p.num_slots or not allowed[slot]:
                if self.invalid_action == "raise":
                    raise ScenarioError(
                        f"actions[{agent!r}]",
                        f"action {action!r} is masked (allowed: "
                        f"{np.flatnonzero(allowed).tolist()})",
                    )
                flags[agent]["invalid"] = True
                actions = {**actions, agent: p.keep}
        for v in deciding:
            agent = self.possible_agents[v]
            slot = int(actions[agent])
            if not p.mask(v)[slot]:
                flags[agent]["conflict"] = True
                slot = p.keep
            p.apply(slot, v, check=False)
            p.decisions += 1
        p.pending.clear()
        reward = self._carry + p.advance()
        self._carry = 0.0
        if self.only_deciding:
            return self._step_deciding([self.possible_agents[v] for v in deciding], reward, flags)
        observations = self._observe()
        info = step_info(p)
        agents = list(self.agents)
        rewards = dict.fromkeys(agents, float(reward))
        terminations = dict.fromkeys(agents, p.finished)
        truncations = dict.fromkeys(agents, p.truncated)
        infos = {a: {**info, **flags[a]} for a in agents}
        if p.done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _keep_forced(self) -> float:
        """Apply ``keep`` to the pending decisions that allow nothing else; run on if none is left.

        Returns:
            The reward of the env steps run meanwhile.
        """
        p = self.process
        reward = 0.0
        while p.pending:
            forced = {v for v, _ in p.pending if int(p.mask(v).sum()) == 1 and p.mask(v)[p.keep]}
            if not forced:
                break
            for v in sorted(forced):
                p.apply(p.keep, v, check=False)
                p.decisions += 1
            left = [(v, periodic) for v, periodic in p.pending if v not in forced]
            p.pending.clear()
            p.pending.extend(left)
            if not p.pending:
                reward += p.advance()
        return reward

    def _step_deciding(
        self, decided: list[str], reward: float, flags: dict[str, dict[str, bool]]
    ) -> tuple[
        dict[str, dict[str, np.ndarray]],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """The rest of :meth:`step` with ``only_deciding``: who is observed and what is owed.

        ``decided`` chose in this step; ``reward`` is the team's reward of the
        env steps since. It is owed to every agent that has decided in the
        episode, and paid when the agent is next observed.
        """
        p = self.process
        if self.auto_keep:
            reward += self._keep_forced()
        for agent in decided:
            self._owed[agent] = 0.0
        for agent in self._owed:
            self._owed[agent] += float(reward)
        info = step_info(p)
        if p.done:
            observed = [a for a in self.possible_agents if a in self._owed]
            named = list(self.agents)
        else:
            observed = [self.possible_agents[v] for v in sorted(self._deciding())]
            named = observed
        observations = self._observe(set(observed))
        rewards = {a: self._owed.pop(a, 0.0) for a in observed}
        terminations = dict.fromkeys(named, p.finished)
        truncations = dict.fromkeys(named, p.truncated)
        infos = {a: {**info, **flags.get(a, {})} for a in named}
        self.acting = [] if p.done else observed
        if p.done:
            self.agents = []
            self._owed = {}
        return observations, rewards, terminations, truncations, infos

    def render(self) -> Any:
        """The underlying env's frame (an RGB array in ``"rgb_array"`` mode), else ``None``."""
        return self.process.env.render() if self.render_mode is not None else None

    def close(self) -> None:
        """Nothing to release."""


def _process(
    scenario: Any,
    course: Any,
    render_mode: Any,
    invalid_action: Any,
    options: dict[str, Any],
) -> Reassignment:
    """The decision process of a wrapper, after checking the wrapper's own arguments."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ScenarioError(
            "render_mode", f"expected None or one of {list(RENDER_MODES)}, got {render_mode!r}"
        )
    _check_invalid(invalid_action)
    if render_mode is not None:
        options = {**options, "render_mode": render_mode}
    return Reassignment(scenario, course, **options)


def _check_invalid(value: Any) -> None:
    if value not in ("raise", "keep"):
        raise ScenarioError("invalid_action", f"expected 'raise' or 'keep', got {value!r}")


def _only_keep(n: int, keep: int) -> npt.NDArray[np.bool_]:
    out = np.zeros(n, dtype=bool)
    out[keep] = True
    return out
