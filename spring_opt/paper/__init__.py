"""The reproduction of Beckerle et al., "Series and Parallel Elastic Actuation", sections III and IV:
every number the paper reports beside this model's, with a verdict each (docs/paper.md).

What each module owns:
  * ``data``: the paper's quoted values (each with its section or figure), the run's grids
    (``Settings``) and the tolerances of the verdicts. The only numbers typed in.
  * ``grid``: fixed springs on the exact model over grids of tasks; minima of sampled curves.
  * ``studies``: Fig. 2 (PEA), Fig. 3 (SEA), Figs. 6/7 (the experimental grid), the topology map.
  * ``offsets``: Fig. 4 and the threshold against the task frequency, through threshold.py.
  * ``assumptions``: the threshold under the paper's assumptions changed one at a time
    (``threshold_sensitivity``).
  * ``rows``, ``specs``: the verdict table as data (one spec per row) and the loop that makes rows.
  * ``reproduction``: ``compute`` (every study, both readings, the table) and ``run`` (and the files).
  * ``report_md``, ``report_json``: one writer per format.
  * ``figures``: the paper's figures (matplotlib, through plots.py).

``spring-opt reproduce`` is ``run``.
"""

from .assumptions import threshold_sensitivity, variants
from .data import PAPER, READINGS, TABLE_READING, Settings, paper, settings
from .reproduction import Reproduction, compute, reading_view, run
from .rows import Row
from .specs import SPECS, table

__all__ = ["PAPER", "READINGS", "SPECS", "TABLE_READING", "Reproduction", "Row", "Settings", "compute", "paper",
           "reading_view", "run", "settings", "table", "threshold_sensitivity", "variants"]
