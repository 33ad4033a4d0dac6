"""Quickstart: the paper's 2D case, its kymograph and its fronts, in a few lines.

    python examples/01_quickstart.py            # the demo case (~20 s)
    SMOKE=1 python examples/01_quickstart.py    # coarse and short (tests)
"""
import os

import matplotlib.pyplot as plt

import detachwave as dw
from detachwave.plot.figures import plot_kymograph
from detachwave.run.demo import demo_base

config = dw.load_config(base=demo_base(quick=bool(os.environ.get("SMOKE"))),
                        overrides=["loading.sliding_velocity=3.0"])
result = dw.simulate(config, os.environ.get("OUT", "runs/quickstart"), overwrite=True, progress=False)
analysis = dw.analyze(result)

forward = analysis.fronts[analysis.fronts.kind == "forward"]
print(f"{len(forward)} forward fronts, median {forward.speed_mean.median():.1f} m/s "
      f"= {forward.ratio_to_rayleigh.median():.2f} c_R")
ax = plot_kymograph(result, analysis)
plt.savefig(os.path.join(os.environ.get("OUT", "runs/quickstart"), "quickstart.png"), dpi=120)
