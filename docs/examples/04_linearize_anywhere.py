"""The models alone: hover trim, exact Jacobians at an arbitrary operating point, and the ZOH
discretization the MPCs predict with.

    python docs/examples/04_linearize_anywhere.py
"""

import math

import numpy as np

import models

p2 = models.get("birotor_appendage")
x_e, u_e = p2.hover()
print("states:", ", ".join(p2.state_names), "| inputs:", ", ".join(p2.input_names))
print("hover thrusts:", np.round(u_e, 4), "N, N, N·m")

x = x_e.copy()
x[p2.state_index("theta1")] = math.radians(30)      # tilted body
x[p2.state_index("theta2_dot")] = 2.0               # swinging appendage, rad/s
A, B, d = p2.affine(x, u_e)                         # ẋ ≈ A x + B u + d near (x, u_e)
dm = p2.discretize(x, u_e, Ts=0.05)                 # x(k+1) = Ad x + Bd u + dd
print("eigenvalues of A at 30°:", np.round(np.linalg.eigvals(A), 3))
print("one-step prediction error of the ZOH model:",
      float(np.abs(dm.Ad @ x + dm.Bd @ u_e + dm.dd
                   - models.Plant(p2).hold(x.tolist(), u_e.tolist(), 0.05)).max()))
