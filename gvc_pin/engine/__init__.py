"""The closed-loop engine: one RK4 stepper (:mod:`.stepper`), one lock-step loop of B >= 1 runs
(:mod:`.loop`) over a backend (:mod:`.backends`: one run on ``pin.aba`` and its controller, or a
batch on ``abaInParallel`` and the batched laws), the conditions the controller meets
(:mod:`gvc_pin.conditions`: schedule, sensor, actuator), the time grid and references (:mod:`.grid`),
the checks of a run's options (:mod:`.checks`) and the recorded rows (:mod:`.recorder`)."""

from ..conditions import NOMINAL, Conditions
from .grid import CHUNK, MAX_STEPS, record_rows, time_grid

__all__ = ["CHUNK", "MAX_STEPS", "NOMINAL", "Conditions", "record_rows", "time_grid"]
