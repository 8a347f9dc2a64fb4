"""The scripted policy: separation-bearing control plus a switching protocol.

:func:`make_policy` builds it by name for an env. Each step the protocol
(thesis Algorithm 7) reads the robots' inboxes and decides who waits and who
follows whom; then the controller turns every robot's own observation into its
action.

Example:
    >>> import formation_env
    >>> from formation_env.baselines import make_policy
    >>> env = formation_env.parallel_env("aibo-diamond", max_cycles=50)
    >>> policy = make_policy("dynamic", env, timeout=15)
    >>> observations, infos = env.reset(seed=0)
    >>> policy.reset()
    >>> actions = policy.act(observations)
    >>> sorted(actions) == sorted(env.agents)
    True
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from formation_env.baselines.aids import FormationAids, aids_on
from formation_env.baselines.controller import ControllerGains, FormationController
from formation_env.baselines.gains import AVOIDANCE, SWITCHES
from formation_env.baselines.protocol import (
    VARIANTS,
    ProtocolConfig,
    ProtocolStats,
    SwitchingProtocol,
)
from formation_env.errors import ScenarioError

__all__ = ["POLICIES", "ScriptedPolicy", "make_policy", "split_params"]

POLICIES: tuple[str, ...] = ("fixed", *VARIANTS)
"""Policy names: ``fixed`` (the initial graph, no protocol: robots never stop or
switch) and the protocol variants ``static``, ``dynamic``, ``dynamic-diagnose``,
``dynamic-ack``, ``centralized``."""

_GAINS = {f.name for f in dataclasses.fields(ControllerGains)}
_PROTOCOL = {f.name for f in dataclasses.fields(ProtocolConfig)} - {"variant"}
BUNDLE = "formation_aids"
"""The parameter that switches every formation aid and the avoidance of obstacles and
robots on (``formation_aids=true``) or off; a switch given by name as well wins over it."""


class ScriptedPolicy:
    """The thesis's controller with an optional switching protocol.

    Attributes:
        name: The policy name.
        controller: The per-robot separation-bearing controller.
        protocol: The switching protocol, ``None`` for ``fixed``.
        aids: The formation aids (:mod:`~formation_env.baselines.aids`), ``None``
            when every switch is off (the thesis's controller).
    """

    def __init__(
        self,
        name: str,
        controller: FormationController,
        protocol: SwitchingProtocol | None,
        aids: FormationAids | None = None,
    ) -> None:
        self.name = name
        self.controller = controller
        self.protocol = protocol
        self.aids = aids

    def reset(self) -> None:
        """Start a new episode (call right after ``env.reset``)."""
        self.controller.reset()
        if self.protocol is not None:
            self.protocol.reset()
        if self.aids is not None:
            self.aids.reset()

    def act(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Every agent's action for this step's observations."""
        aids = self.aids
        if aids is None:
            halted = self.protocol.step(observations) if self.protocol is not None else frozenset()
            actions = self.controller.act(observations, halted)
            if self.protocol is not None:
                self.protocol.commanded(actions)
            return actions
        inboxes = aids.exchange(observations)
        halted = (
            self.protocol.step(observations, inboxes) if self.protocol is not None else frozenset()
        )
        actions = self.controller.act(observations, halted, aids.prepare(observations))
        if self.protocol is not None:
            self.protocol.commanded(actions)
        aids.send(observations)
        return actions

    @property
    def stats(self) -> ProtocolStats:
        """Switch counts of the episode so far (all zero for ``fixed``)."""
        return self.protocol.stats if self.protocol is not None else ProtocolStats()

    def __repr__(self) -> str:
        return f"ScriptedPolicy({self.name!r})"


def split_params(name: str, params: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Check a policy name and split its parameters into controller gains and protocol settings.

    Raises:
        ScenarioError: An unknown policy or parameter, or protocol settings for ``fixed``.
    """
    if name not in POLICIES:
        raise ScenarioError("policy", f"unknown policy {name!r}; policies are {list(POLICIES)}")
    unknown = sorted(set(params) - _GAINS - _PROTOCOL - {BUNDLE})
    if unknown:
        raise ScenarioError(
            unknown[0],
            f"unknown policy parameter; parameters are {sorted(_GAINS | _PROTOCOL | {BUNDLE})}",
        )
    gains = {k: v for k, v in params.items() if k in _GAINS}
    if BUNDLE in params:
        bundle = params[BUNDLE]
        if not isinstance(bundle, bool):
            raise ScenarioError(BUNDLE, f"expected true or false, got {bundle!r}")
        gains = {**dict.fromkeys((*SWITCHES, AVOIDANCE, "avoid_robots"), bundle), **gains}
    config = {k: v for k, v in params.items() if k in _PROTOCOL}
    if name == "fixed" and config:
        raise ScenarioError(sorted(config)[0], "the fixed policy runs no protocol")
    return gains, config


def make_policy(name: str, env: Any, **params: Any) -> ScriptedPolicy:
    """The scripted policy ``name`` (one of :data:`POLICIES`) for ``env``.

    Args:
        name: ``fixed``, ``static``, ``dynamic``, ``dynamic-diagnose``, ``dynamic-ack``
            or ``centralized``.
        env: A ``formation_v0`` parallel env.
        **params: Fields of :class:`~formation_env.baselines.controller.ControllerGains`
            (``law``, gains, ...) and of
            :class:`~formation_env.baselines.protocol.ProtocolConfig` (``timeout``,
            ``table_step``, ...), by name; the formation aids
            (:data:`~formation_env.baselines.gains.SWITCHES`) and the avoidance
            (``avoidance``, ``avoid_robots``) are gains, all off by default, or
            all on at once with ``formation_aids=True``.

    Raises:
        ScenarioError: An unknown policy or parameter, or a bad value (named).
    """
    gains, config = split_params(name, params)
    controller = FormationController(env, **gains)
    protocol = None if name == "fixed" else SwitchingProtocol(env, variant=name, **config)
    aids = FormationAids(env, controller.batch) if aids_on(controller.gains) else None
    return ScriptedPolicy(name, controller, protocol, aids)
