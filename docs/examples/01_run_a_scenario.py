"""Run one scenario, read its metrics and violations, and save the response as a plotly page.

    python docs/examples/01_run_a_scenario.py [OUT_DIR]
"""

import sys
from pathlib import Path

from workbench import Scenario, exceeded, response_figure, run

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
out.mkdir(parents=True, exist_ok=True)

scenario = Scenario(model="birotor_appendage", controller="ampc", duration=10.0,
                    initial={"theta1": 30.0},  # degrees in scenarios, SI in results
                    reference={"x": 1.0})
result = run(scenario)
print(f"{result.status}: x settles in {result.metrics['x']['settling_time']} s, "
      f"θ2 within [{result.metrics['theta2']['peak_min_deg']:.1f}°, "
      f"{result.metrics['theta2']['peak_max_deg']:.1f}°]")
print("bounds exceeded:", exceeded(result) or "none")
print("solver: median step", f"{result.solver['step_ms_median']:.2f} ms")
response_figure([result]).write_html(out / "01_ampc.html")
print("wrote", out / "01_ampc.html")
