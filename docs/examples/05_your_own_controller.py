"""Anything with ``sample_time``, ``step(t, x)`` and ``stats()`` is a controller the engine can
fly (controllers.SampledController): here a saturated PD on the body angle with a fixed
thrust, on the nonlinear plant.

    python docs/examples/05_your_own_controller.py
"""

import math

import numpy as np

import controllers
import models


class BodyAnglePD:
    """Differential thrust from the body angle and rate; total thrust at hover."""

    sample_time = 0.02  # s

    def __init__(self, model: models.Model, kp: float = 2.0, kd: float = 0.4) -> None:
        self.model, self.kp, self.kd = model, kp, kd
        self.u_e = model.hover()[1]
        self.steps = 0

    def step(self, t: float, x: np.ndarray) -> np.ndarray:
        self.steps += 1
        m = self.model
        torque = -self.kp * x[m.state_index("theta1")] - self.kd * x[m.state_index("theta1_dot")]
        u = self.u_e.copy()
        u[m.input_index("F1")] -= torque
        u[m.input_index("F2")] += torque
        return u

    def stats(self) -> dict:
        return {"steps": self.steps}


p1 = models.get("birotor")
pd = BodyAnglePD(p1)
assert isinstance(pd, controllers.SampledController)
x0 = p1.hover()[0].copy()
x0[p1.state_index("theta1")] = math.radians(20)
run = controllers.simulate(models.Plant(p1, "nonlinear", [0, 0], [30, 30]), pd, x0, 5.0)
theta = np.degrees(run.x[:, p1.state_index("theta1")])
print(f"{run.status}: θ1 from {theta[0]:.1f}° to {theta[-1]:.2f}° in 5 s, "
      f"{run.stats['steps']} control steps")
