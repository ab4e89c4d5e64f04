"""MPC, the thesis' A-MPC, LTV A-MPC and NMPC on the same large-tilt step: cost, smoothness,
bounds and solver time side by side.

    python docs/examples/03_mpc_family.py
"""

from workbench import Scenario, run

print(f"{'controller':10s} {'cost':>8s} {'x settle s':>10s} {'thrust TV N':>12s} "
      f"{'θ2 excess °':>12s} {'ms/step':>8s}")
for controller in ("mpc", "ampc", "ampc_ltv", "nmpc"):
    r = run(Scenario(model="birotor_appendage", controller=controller, duration=10.0,
                     initial={"theta1": 30.0}, reference={"x": 1.0}))
    s = r.summary
    print(f"{controller:10s} {s['cost_integral']:8.3f} {r.metrics['x']['settling_time']:10.2f} "
          f"{s['thrust_total_variation']:12.2f} {s['bound_excess_deg']:12.3f} "
          f"{r.solver['step_ms_median']:8.2f}")
