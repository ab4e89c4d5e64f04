"""One of the thesis' experiments as data: run it under both presets and write its report.

    python docs/examples/07_reproduce_an_experiment.py [OUT_DIR]
"""

import sys
from pathlib import Path

from workbench import list_experiments, reproduce

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
print("experiments:", ", ".join(e.id for e in list_experiments()))
paths = reproduce(["table_6_3"], out_dir=out / "07_report")
print("wrote", ", ".join(str(p) for p in paths))
