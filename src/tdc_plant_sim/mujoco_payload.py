"""The payload of the ``mujoco`` plant: a body's mass in the compiled ``MjModel``, changeable
at run time (the rules: :mod:`tdc_plant_sim.mujoco_plant`).

A body without a joint of its own (a tool or payload body fixed to the flange) is the
payload: its mass is replaced and its inertia scales with it (same radius of gyration; a
body of zero mass in the model stays a point mass). A body with a joint of its own is a link
the arm moves (a zoo model's flange link): it keeps its mass and inertia and carries the
payload on top, a point mass at its centre of mass.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tdc_control.params import ConfigError, finite_float


def find_body(mj: Any, model: Any, name: str, where: str) -> int:
    """The id of body ``name`` of ``model``, or a ConfigError naming ``where`` (the model
    file) and the bodies it has."""
    body = mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, name)
    if body < 0:
        bodies = [mj.mj_id2name(model, mj.mjtObj.mjOBJ_BODY, b) for b in range(1, model.nbody)]
        raise ConfigError(f'mujoco.payload_body: {where} has no body named '
                          f'{name!r} (bodies: {", ".join(map(repr, bodies))})')
    return body


class Payload:
    """The payload body ``body`` of ``model`` (−1: none), with its mass (kg) and inertia
    (kg·m², principal) as loaded."""

    def __init__(self, model: Any, body: int) -> None:
        self.model = model
        self.body = body
        self.mass0 = 0.0
        self.inertia0 = np.zeros(3)
        # A body with a joint of its own is a link the arm moves (a zoo model's flange
        # link): the payload is carried by it, added to its mass. A body without one (a
        # tool or payload body fixed to the flange) is the payload: its mass is replaced.
        self.on_link = bool(body >= 0 and model.body_jntnum[body] > 0)
        if body >= 0:
            self.mass0 = float(model.body_mass[body])
            self.inertia0 = model.body_inertia[body].copy()

    @property
    def as_loaded(self) -> float:
        """The payload as in the model (kg): the body's mass, or 0 on a moving link."""
        return 0.0 if self.on_link else self.mass0

    @property
    def mass(self) -> float:
        """The payload now (kg): the payload body's mass, or what a moving link carries on
        top of its own."""
        mass = float(self.model.body_mass[self.body])
        return mass - self.mass0 if self.on_link else mass

    def set_mass(self, mass: float) -> None:
        """Make the payload ``mass`` (kg, finite, >= 0) in the model's body masses and
        inertias; the constants derived from them are the caller's to recompute
        (``mj_setConst``)."""
        mass = finite_float('mujoco.payload_mass', mass)
        if mass < 0:
            raise ConfigError(f'mujoco.payload_mass: {mass!r} must be >= 0')
        m, b = self.model, self.body
        if self.on_link:
            # A moving link keeps its own mass and inertia: the payload adds a point mass at
            # its centre of mass (no inertia about it). Replacing them would leave the link
            # without inertia at mass 0, and M(θ) singular.
            m.body_mass[b] = self.mass0 + mass
        else:
            m.body_mass[b] = mass
            ratio = mass / self.mass0 if self.mass0 > 0 else 0.0
            m.body_inertia[b] = self.inertia0 * ratio
