"""The paper's quoted values and the reproduction's settings: the only numbers typed in.

``PAPER`` holds every value the paper prints that the reproduction compares with or starts from, each
with the section or figure that says it. ``Settings`` are the grids a run evaluates on (``settings``:
full or quick), and the tolerances below are what "agrees" means in the verdict table, each with its
reason. Nothing here is computed.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model.problem import SEA_REVERSALS


@dataclass(frozen=True)
class Quote:
    value: object          # a number, or a tuple of them
    unit: str
    where: str             # where the paper says it


PAPER = {
    "amplitude_deg": Quote(15.0, "deg", "III, eq. (15)"),
    "tuned_offset_deg": Quote(10.0, "deg", "III-A, Fig. 2"),
    "fig23_offsets_deg": Quote((0.0, 25.0), "deg", "III ('offset values of 0° to 25°')"),
    "k_p_caption": Quote(4.5, "N·m/rad", "Fig. 2 caption"),
    "k_s_fig3": Quote(4.0, "N·m/rad", "Fig. 3 caption"),
    "theta_nl_deg": Quote(17.3, "deg", "III-A"),
    "omega_rs": Quote(6.0, "rad/s", "III-A"),
    "omega_rl": Quote(8.1, "rad/s", "III-A"),
    "peak_power_rs_W": Quote(0.6, "W", "III-A ('reduced to about 0.6 W ... at ω_rs')"),
    "peak_power_rl_W": Quote(2.8, "W", "III-A ('... and 2.8 W at ω_rl')"),
    "mech_energy_opt": Quote(7.9, "rad/s", "III-A"),
    "elec_energy_opt": Quote(7.0, "rad/s", "III-A"),
    "sea_power_min_range": Quote((7.1, 7.3), "rad/s", "III-B ('between 7.3 and 7.1 rad/s')"),
    "sea_weak_min": Quote(3.7, "rad/s", "III-B ('less distinct minimum ... 3.7 rad/s')"),
    "fit_offsets_deg": Quote((0.0, 15.0, 30.0, 45.0), "deg", "III-C"),
    "threshold_deg": Quote(36.0, "deg", "III-C, V"),
    "omega_rs_exp": Quote(5.6, "rad/s", "IV-B"),
    "omega_a_exp": Quote(7.4, "rad/s", "IV-B"),
    "exp_pea_a": Quote((10.0, 5.0, 0.89), "deg, rad/s, J", "IV-B (0.89 J at 5 rad/s, 10°)"),
    "exp_pea_b": Quote((15.0, 6.0, 0.86), "deg, rad/s, J", "IV-B (0.86 J at 6 rad/s, 15°)"),
    "exp_sea": Quote((0.0, 7.0, 0.25), "deg, rad/s, J", "IV-B (0.25 J at 7 rad/s, 0°)"),
    "exp_sea_min_J": Quote(0.24, "J", "IV-B ('minimum of the SEA (0.24 J)')"),
    "exp_pea_min_J": Quote(0.9, "J", "IV-B ('... that of the PEA (0.9 J)')"),
    "pea_stiffness_range_exp": Quote((0.3, 2.3), "N·m/rad", "IV (PEA springs)"),
    "sea_stiffness_range_exp": Quote((2.0, 10.0), "N·m/rad", "IV (SEA springs)"),
}


def paper(key: str):
    """The value the paper prints for ``key`` (of PAPER)."""
    return PAPER[key].value


#: The readings of the SEA's link reversals, the table's first: the paper's numbers come from its own
#: approximation; the default (docs/model.md) is shown beside them.
TABLE_READING = "paper"
READINGS = (TABLE_READING,) + tuple(r for r in SEA_REVERSALS if r != TABLE_READING)

#: Fig. 2 is drawn for both readings of its stiffness: what its numbers imply, and the caption's.
FIG2_STIFFNESSES = (6.0, paper("k_p_caption"))
#: Fig. 4's fixed-task reading at these frequencies: the paper's ω_rs,PEA of Fig. 2 and its electrical
#: optimum (also the SEA's experimental minimum).
FIG4_FREQS = (paper("omega_rs"), paper("elec_energy_opt"))
#: The experimental grid (Figs. 6, 7) is not printed: the Fig. 2/3 offsets in 5° steps and the
#: integer frequencies around the quoted minima. An assumption, stated in the report.
EXPERIMENT_OFFSETS_DEG = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0)
EXPERIMENT_FREQS = (4.0, 5.0, 6.0, 7.0, 8.0)
#: The band of task frequencies over which the rules' threshold is traced [rad/s].
RULE_THRESHOLD_FREQS = (4.0, 9.0)

#: A minimum is "flat" over the frequencies whose value is within this of it (a plateau: without viscous
#: friction the PEA's positive mechanical work is Coulomb work alone over a band of frequencies).
FLAT_MINIMUM_REL = 1e-6
#: Metrics searched for a minimum near ω_r1 (the paper's "less distinct minimum at 3.7 rad/s").
WEAK_MINIMUM_METRICS = ("peak_mech_power_W", "energy_mech_J", "energy_elec_J", "current_rms_A", "current_peak_A")

# --- what "agrees" means in the verdict table -------------------------------------------------------------

#: Natural frequencies and angles agree within this (the paper prints one decimal, ~1 %, of rounded inputs).
NATURAL_TOL = 0.02
#: Frequencies of minima agree within this (the paper reads them off plotted surfaces with flat valleys).
MINIMUM_TOL = 0.05
#: Experimental energies agree within this (the paper calls its model 'in good accordance').
EXPERIMENT_TOL = 0.15
#: "about 0.6 W": a peak power within this relative distance agrees.
POWER_TOL = 0.2
#: A threshold within this distance of the paper's 36° agrees (its fits are through four points).
THRESHOLD_TOL_DEG = 3.0
#: "roughly constant": (max − min) / mean below this.
FLAT_TOL = 0.1


@dataclass(frozen=True)
class Settings:
    """Grids of one run. ``quick``: coarser everywhere, same quantities."""

    quick: bool
    grid_offset_step_deg: float      # Figs. 2, 3 surfaces
    grid_freq_step: float
    scan_freq_step: float            # 1-D frequency scans for the argmins (refined by a parabola)
    sea_offset_step_deg: float       # SEA power minimum against offset
    curve_offset_step_deg: float     # Fig. 4 fine curves (fixed springs, rules)
    optimal_offset_step_deg: float   # Fig. 4 optimal designs: scan, then Brent's method
    optimal_xtol_deg: float
    threshold_freqs: tuple           # threshold against task frequency, optimal designs
    rule_threshold_freq_step: float
    map_offset_step_deg: float
    map_freq_step: float
    sensitivity_optimal: bool        # optimal designs for every variant (else for the two readings only)
    freq_range: tuple = (2.0, 10.0)
    map_offsets: tuple = (0.0, 60.0)
    curve_offsets: tuple = (0.0, 90.0)


FULL = Settings(False, 1.0, 0.05, 0.005, 1.0, 0.5, 7.5, 0.01,
                (4.5, 5.0, 5.25, 5.5, 5.75, 6.0, 6.5, 7.0, 7.5, 8.0), 0.05, 5.0, 0.5, True)
QUICK = Settings(True, 2.5, 0.2, 0.02, 5.0, 2.0, 15.0, 0.1, (5.25, 5.5, 6.0, 7.0), 0.25, 15.0, 2.0, False)


def settings(quick: bool = False) -> Settings:
    return QUICK if quick else FULL
