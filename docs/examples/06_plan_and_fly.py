"""The MPC-Graph planner: cover the thesis' map with rectangles, search the overlap graph and
fly the path with A-MPC on the nonlinear plant. The flight's JSON keys are those of
``workbench plan MAP --json``.

    python docs/examples/06_plan_and_fly.py
"""

from workbench.engine import planning

flight = planning.fly("thesis", seed=0).to_dict()
print(f"{len(flight['nodes'])} rectangles, path through nodes {flight['path']}")
print(f"flight: {flight['status']} after {flight['trajectory']['t'][-1]:.1f} s, "
      f"{flight['violations']['count']} node-constraint violations")
