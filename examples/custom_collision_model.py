"""
A collision model of your own
=============================

Registered by name and run through the TOML configuration.

Run it::

    python examples/custom_collision_model.py

``Damped`` is DPS whose restitution falls as the cloud's particles move
faster (``e_c = max(0.5, 1 - v_rms / w0)``), written as a new
model to show the parts: a subclass of a collision model with its
``from_config`` and ``describe``, registered in ``COLLISION_MODELS``, after
which ``collisions = "damped"`` is a valid value in a config file. (The law is
applied per sub-step from the cloud's rms speed, to keep the example short;
a law per collision would change the kernel.)
"""

from __future__ import annotations

import numpy as np

from stocoll.collisions import COLLISION_MODELS, DeterministicCollisions
from stocoll.config import load_config
from stocoll.simulation import Simulation


@COLLISION_MODELS.register("damped", replace=True)
class Damped(DeterministicCollisions):
    """Hard spheres whose restitution falls with the cloud's rms speed ``s``: ``e_c = max(0.5, 1 - s / w0)``."""

    def __init__(self, w0: float = 2.0):
        super().__init__(restitution=1.0)
        self.w0 = w0

    @classmethod
    def from_config(cls, cloud_config):
        return cls()

    def advance(self, cloud, ctx):
        speed = float(np.sqrt(np.mean(cloud.v**2)))
        self.restitution = max(0.5, 1.0 - speed / self.w0)
        return super().advance(cloud, ctx)

    def describe(self) -> str:
        return f"damped hard spheres (e_c = max(0.5, 1 - |v|_rms / {self.w0:g} m/s))"


def main(argv=None) -> dict:
    config = load_config("smoke", ["run.stop_steps=12", 'particles.2.collisions="damped"'])
    sim = Simulation(config, write=False)
    print(sim.particles["colliding"])
    summary = sim.run(progress=False)
    a = summary["particles"]["colliding"]
    print(f"damped cloud: q_p^2 = {a['q_p2']:.4f} m^2/s^2 after {int(a['collisions_total'])} collisions, "
          f"e_c now {sim.particles['colliding'].collisions.restitution:.3f}")
    return summary


if __name__ == "__main__":
    main()
