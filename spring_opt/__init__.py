"""spring_opt: which elastic actuator topology to build for a cyclic task, and which spring.

The three-line path::

    import spring_opt as so
    task = so.Trajectory.sinusoid(offset_rad=0.52, amplitude_rad=0.26, freq_rad_s=6.0)
    so.evaluate(so.Design.from_values("sea", k_s=4.0), task).metrics["energy_elec_J"]
"""

from .errors import SpringOptError
from .model.natural import natural_frequencies
from .model.period import Evaluation, evaluate, time_series
from .model.problem import Problem, load_problem
from .model.topology import DEFAULT_TOPOLOGIES, TOPOLOGY_SPECS, Design
from .model.trajectory import Trajectory
from .optimise.design import Bounds, DesignStudy, TopologyDesign, design, precompile
from .optimise.objectives import OBJECTIVES, Limits
from .optimise.tolerance import Tolerance
from .selection.select import Selection, select
from .tasks.taskset import TaskSet, load_task_set

#: Entry points loaded on first use (their modules pull in scipy, CVODES or the map machinery, which
#: ``import spring_opt`` need not pay for): name -> module.
_LAZY = {
    "topology_map": "maps.topology_map", "read_map": "maps.map_store", "simulate": "closed_loop.simulate",
    "off_design": "optimise.sensitivity", "pea_sea_threshold": "maps.threshold",
    "design_task_set": "optimise.taskset_design", "load_trajectory_file": "tasks.trajectory_fit",
    "load_catalogue": "selection.catalogue",
    "load_robot": "robot.urdf", "load_joint_trajectory": "robot.task", "evaluate_robot": "robot.evaluate",
    "robot_time_series": "robot.evaluate", "Biarticular": "robot.springs", "design_robot": "robot.design",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'spring_opt' has no attribute '{name}'")


__all__ = ["precompile", "Bounds", "Design", "DesignStudy", "Evaluation", "Limits", "OBJECTIVES", "Tolerance",
           "TopologyDesign",
           "design", "Problem", "SpringOptError", "DEFAULT_TOPOLOGIES", "TOPOLOGY_SPECS", "TaskSet", "Trajectory",
           "load_task_set",
           "evaluate", "load_problem", "natural_frequencies", "select", "Selection", "time_series", *_LAZY]
