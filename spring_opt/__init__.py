"""spring_opt: which elastic actuator topology to build for a cyclic task, and which spring.

The three-line path::

    import spring_opt as so
    task = so.Trajectory.sinusoid(offset_rad=0.52, amplitude_rad=0.26, freq_rad_s=6.0)
    so.evaluate(so.Design.from_values("sea", k_s=4.0), task).metrics["energy_elec_J"]
"""

from .design import Bounds, DesignStudy, TopologyDesign, design
from .errors import SpringOptError
from .model import Evaluation, evaluate, time_series
from .natural import natural_frequencies
from .objectives import OBJECTIVES, Limits
from .problem import Problem, load_problem
from .selection import Selection, select
from .taskset import TaskSet, load_task_set
from .topology import TOPOLOGIES, Design
from .trajectory import Trajectory

__all__ = ["Bounds", "Design", "DesignStudy", "Evaluation", "Limits", "OBJECTIVES", "TopologyDesign",
           "design", "Problem", "SpringOptError", "TOPOLOGIES", "TaskSet", "Trajectory", "load_task_set",
           "evaluate", "load_problem", "natural_frequencies", "select", "Selection", "time_series"]
