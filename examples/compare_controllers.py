"""Every registered controller on one scenario, as the README's Markdown table.

    .venv/bin/python examples/compare_controllers.py                     # the paper's scenario
    .venv/bin/python examples/compare_controllers.py --payload 5@tool --torque-limit 300 \\
        --noise 0.0005,0.005 --control-rate 200 --seed 1                  # the worked example

Any gvc-sim option may follow; the run is the same as ``gvc-sim yasukawa --controller all ...``.
"""

from __future__ import annotations

import sys

import numpy as np

from gvc_pin.cli import prepare, summarize
from gvc_pin.scenario import run

COLUMNS = (
    ("‖θ̃‖(3 s) [rad]", lambda s: s["at"]["3"]["e_norm"], ".2e"),
    ("K(3 s) [J]", lambda s: s["at"]["3"]["kinetic_energy"], ".2e"),
    ("∫‖θ̃‖dt [rad s]", lambda s: s["metrics"]["e_int"], ".3f"),
    ("max ‖θ̃‖ after t_f [rad]", lambda s: s["metrics"]["e_max_after_tf"], ".3f"),
    ("∫‖τ‖²dt [N² m² s]", lambda s: s["metrics"]["effort"], ".3g"),
    ("peak |τ| [N m]", lambda s: max(s["max_abs_tau"]), ".0f"),
    ("time saturated", lambda s: s["metrics"]["saturated_fraction"], ".2f"),
)


def main(argv: list[str]) -> None:
    _, robot, scenario, names = prepare(["yasukawa", "--controller", "all", *argv])
    with np.errstate(all="ignore"):
        summary = summarize(run(robot, scenario, names), scenario)
    print("| controller | " + " | ".join(c[0] for c in COLUMNS) + " |")
    print("|---|" + "---:|" * len(COLUMNS))
    for name, s in summary.items():
        print(f"| `{name}` | " + " | ".join(format(get(s), fmt) for _, get, fmt in COLUMNS) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
