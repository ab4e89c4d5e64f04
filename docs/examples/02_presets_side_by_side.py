"""The thesis' quirks change results: the same LQR step under both presets, and the
conventional partner beside the appendage vehicle.

    python docs/examples/02_presets_side_by_side.py [OUT_DIR]
"""

import sys
from pathlib import Path

from workbench import Scenario, response_figure, run

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
out.mkdir(parents=True, exist_ok=True)

results = []
for model in ("birotor", "birotor_appendage"):
    for preset in ("thesis", "consistent"):
        r = run(Scenario(model=model, preset=preset, controller="lqr", duration=10.0,
                         initial={"theta1": 5.0}, reference={"x": 1.0, "z": 1.0}))
        results.append(r)
        print(f"{model:18s} {preset:10s} x settles {r.metrics['x']['settling_time']:.2f} s, "
              f"z settles {r.metrics['z']['settling_time']:.2f} s, "
              f"thrust effort {r.summary['thrust_effort']:.3f} N·s")
response_figure(results, states=["x", "z", "theta1"]).write_html(out / "02_presets.html")
