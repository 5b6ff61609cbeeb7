"""gvc-pin: classical and GVC sliding-mode control of robot arms on Pinocchio.

Herman, "Sliding mode control of rigid manipulators using generalized velocity components":
the classical Slotine-Li controller (eq. 8) and the same written in inertial quasi-velocities
(eqs. 2-6, 9, 10), simulated with Pinocchio's ABA and fixed-step RK4.
"""

from . import results
from .conditions import Conditions
from .controllers import (
    GVC,
    NQV,
    Classical,
    Controller,
    available_controllers,
    controller_class,
    make_controller,
    register_controller,
)
from .plant import Plant
from .result import SimulationDiverged, SimulationResult, read_csv
from .results import load_results
from .robot import Robot, RobotError, load_robot
from .scenario import Scenario, paper_scenario, run
from .simulate import simulate
from .trajectories import Motion, Quintic, make_trajectory, register_trajectory, trajectory_kinds
from .version import __version__ as __version__


def __getattr__(name: str):
    """``gvc_pin.plots`` and ``gvc_pin.view`` on first use (matplotlib and meshcat take a while to import)."""
    if name in ("plots", "view", "study", "bench"):
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'gvc_pin' has no attribute {name!r}")


__all__ = [
    "GVC",
    "NQV",
    "Classical",
    "Conditions",
    "Controller",
    "Motion",
    "Plant",
    "Quintic",
    "Robot",
    "RobotError",
    "Scenario",
    "SimulationDiverged",
    "SimulationResult",
    "available_controllers",
    "controller_class",
    "load_results",
    "load_robot",
    "make_controller",
    "make_trajectory",
    "paper_scenario",
    "read_csv",
    "register_controller",
    "register_trajectory",
    "results",
    "run",
    "simulate",
    "trajectory_kinds",
]
