"""gvc-pin: classical and GVC sliding-mode control of robot arms on Pinocchio.

Herman, "Sliding mode control of rigid manipulators using generalized velocity components":
the classical Slotine-Li controller (eq. 8) and the same written in inertial quasi-velocities
(eqs. 2-6, 9, 10), simulated with Pinocchio's ABA and fixed-step RK4.
"""

from .controllers import GVC, Classical
from .robot import Robot, RobotError, load_robot
from .scenario import Scenario, paper_scenario, run
from .simulate import SimulationDiverged, SimulationResult, read_csv, simulate
from .trajectory import Quintic

__version__ = "0.1.0"

__all__ = [
    "GVC",
    "Classical",
    "Quintic",
    "Robot",
    "RobotError",
    "Scenario",
    "SimulationDiverged",
    "SimulationResult",
    "load_robot",
    "paper_scenario",
    "read_csv",
    "run",
    "simulate",
]
