"""The insect's own control (world side): behaviour, stimulation responses, motor control.

Each control step the brain picks a locomotion goal -- the active stimulation response if
there is one, else its behaviour (natural walking, or a protocol baseline) -- and turns it into
a CPG input. A stimulus interrupts the behaviour; the behaviour resumes when the response ends.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from controllers.api import StimulationCommand
from cyborgsim.body.cpg import CpgInput
from cyborgsim.body.locomotion import BodyState, MotorControl, MotorGoal
from cyborgsim.body.profiles import InsectProfile
from cyborgsim.body.stimulation import StimulationResponder


class Behaviour(Protocol):
    """What the insect does when no stimulus drives it."""

    def step(self, body: BodyState) -> MotorGoal: ...

    def interrupt(self, body: BodyState) -> None:
        """A stimulation response takes over now (the behaviour may resume differently)."""

    @property
    def regime(self) -> str:
        """What the behaviour is doing now, one of ``cyborgsim.analysis.regimes.REGIMES``."""


class SteadyWalk:
    """Protocol baseline: walk straight at the insect's natural speed (or stand)."""

    def __init__(self, speed_mps: float):
        self.speed_mps = speed_mps

    def step(self, body: BodyState) -> MotorGoal:
        return MotorGoal(self.speed_mps, 0.0)

    def interrupt(self, body: BodyState) -> None:
        return None

    @property
    def regime(self) -> str:
        return "walking" if self.speed_mps > 0.0 else "stopped"


class InsectBrain:
    """One insect: behaviour + stimulation responder + motor control."""

    def __init__(self, profile: InsectProfile, behaviour: Behaviour, rng: np.random.Generator,
                 motor: MotorControl | None = None):
        self.profile = profile
        self.behaviour = behaviour
        self.responder = StimulationResponder(profile, rng)
        self.motor = motor or MotorControl()
        self._responding = False
        self.goal = MotorGoal()

    def receive(self, cmd: StimulationCommand | None, t_s: float) -> bool:
        """A command from the backpack; bad ones are rejected and logged (never raised)."""
        if cmd is None:
            return False
        return self.responder.deliver(cmd, t_s, self.profile.natural_speed_mps)

    @property
    def responding(self) -> bool:
        return self._responding

    @property
    def regime(self) -> str:
        """The motion regime now (ground truth for studies, ``cyborgsim.analysis.regimes``)."""
        return "stimulated" if self._responding else self.behaviour.regime

    def step(self, body: BodyState, dt_s: float) -> CpgInput:
        goal = self.responder.goal(body.t_s)
        if goal is not None:
            if not self._responding:
                self.behaviour.interrupt(body)
            self._responding = True
        else:
            self._responding = False
            goal = self.behaviour.step(body)
        self.goal = goal
        return self.motor.command(goal)
