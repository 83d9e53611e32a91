"""The numbers docs/model.md quotes: convergence with the number of samples and the energy balance.

    python benchmarks/model_tables.py

Prints Markdown tables for the paper's tuned PEA (k_p = 6 N·m/rad, θ_nl = 17.3°, offset 10°, 7 rad/s)
and SEA (k_s = 4 N·m/rad, offset 0°, 7 rad/s), amplitude 15°, on the default problem:
  1. energy_elec_J for N = 64 … 4096 against N = 16384, for the model's quadrature (Exact.integrator,
     jump-corrected) and for the plain rectangle rule of the same sampled rows;
  2. the energy balance over one period at N = 256: every loss computed in numpy from the time-series
     rows and the trajectory samples (as tests/test_model.py does), and the residual;
  3. the smooth model's energy_elec_J against the exact one as the smoothing widths shrink, N = 256.
"""

from __future__ import annotations

import math

import numpy as np

import spring_opt as so
from spring_opt.model.period import period_functions
from spring_opt.model.trajectory import sample_numeric

REFERENCE = 16384
COUNTS = [64, 128, 256, 512, 1024, 2048, 4096]
CASES = {
    "PEA k_p=6, θ_nl=17.3°, 10°, 7 rad/s": (
        so.Design.from_values("pea", k_p=6.0, theta_nl_rad=math.radians(17.3)),
        so.Trajectory.sinusoid(math.radians(10), math.radians(15), 7.0)),
    "SEA k_s=4, 0°, 7 rad/s": (
        so.Design.from_values("sea", k_s=4.0), so.Trajectory.sinusoid(0.0, math.radians(15), 7.0)),
}


def convergence_table(problem) -> None:
    print("| case | N | energy_elec_J | rel. error | plain rectangle rule | rel. error |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, (design, task) in CASES.items():
        ref = so.evaluate(design, task, problem=problem, n_samples=REFERENCE).metrics["energy_elec_J"]
        model_err, plain_err = [], []
        for n in COUNTS:
            value = so.evaluate(design, task, problem=problem, n_samples=n).metrics["energy_elec_J"]
            plain = so.time_series(design, task, problem=problem, n_samples=n)["elec_power_W"].sum() * task.period_s / n
            model_err.append(abs(value / ref - 1))
            plain_err.append(abs(plain / ref - 1))
            print(f"| {name} | {n} | {value:.8f} | {model_err[-1]:.1e} | {plain:.8f} | {plain_err[-1]:.1e} |")
        print(f"| {name} | {REFERENCE} (reference) | {ref:.8f} | | | |")
        slope = [-np.polyfit(np.log(COUNTS), np.log(e), 1)[0] for e in (model_err, plain_err)]
        print(f"| {name} | observed order (least squares, N = 64…4096) | | {slope[0]:.2f} | | {slope[1]:.2f} |")


def energy_terms(problem, design, task, n):
    rows = so.time_series(design, task, problem=problem, n_samples=n)
    d = sample_numeric(task, n)
    dt = task.period_s / n
    k_p, _, c_s = design.model_variables()
    rate = (problem.J_l2_kg_m2 * d[3] + problem.nu_l2_Nms_rad * d[2]
            + (problem.Mgl_Nm * np.cos(d[0]) + k_p) * d[1])
    link, shaft = d[1], d[1] + c_s * rate
    current, mech = rows["current_A"], rows["mech_power_W"]
    c = np.where(mech > 0, 1 / problem.eta_tr, problem.eta_tr)
    inductive = rows["voltage_V"] - problem.R_ohm * current - problem.k_t_Nm_A * rows["motor_speed_rad_s"]
    terms = {
        "net electrical energy ∫U I": rows["elec_power_W"],
        "copper loss ∫R I²": problem.R_ohm * current**2,
        "motor viscous loss ∫ν_m θ̇_m²": problem.nu_m_Nms_rad * (problem.gear_ratio * shaft) ** 2,
        "gearbox-shaft friction ∫(T_c,l1 abs(q̇) + ν_l1 q̇²)": problem.T_c_l1_Nm * np.abs(shaft)
        + problem.nu_l1_Nms_rad * shaft**2,
        "link friction ∫(T_c,l2 abs(θ̇) + ν_l2 θ̇²)": problem.T_c_l2_Nm * np.abs(link) + problem.nu_l2_Nms_rad * link**2,
        "gearbox loss ∫(C − 1) P_mech": (c - 1) * mech,
        "neglected Coulomb step in q: c_s T_c,l2 ∫sign(θ̇) dT_s/dt": c_s * problem.T_c_l2_Nm * np.sign(link) * rate,
        "inductance L∫I dI/dt (jumps excluded)": inductive * current,
    }
    return {k: float(v.sum() * dt) for k, v in terms.items()}


def reversal_terms(problem, design, task, n):
    """The reversal term of the default reading, split as docs/model.md does: the spring's work
    Σ Δq (T_s⁻ + T_s⁺)/2, the gearbox shaft's friction T_c,l1 Σ abs(Δq) and the gearbox loss Σ (C − 1) W,
    from the model's own energy_reversal_J with the real and an ideal (η = 1) gearbox."""
    metrics = so.evaluate(design, task, problem=problem, n_samples=n).metrics
    if "energy_reversal_J" not in metrics:
        return {key: 0.0 for key in REVERSAL_ROWS}
    energy = metrics["energy_reversal_J"]
    work = so.evaluate(design, task, problem=problem.replace(eta_tr=1.0), n_samples=n).metrics["energy_reversal_J"]
    reversals = 2  # a sinusoid's turning points
    friction = problem.T_c_l1_Nm * reversals * 2 * problem.T_c_l2_Nm * design.model_values()["c_s"]
    return dict(zip(REVERSAL_ROWS, (work - friction, friction, energy - work), strict=True))


REVERSAL_ROWS = ("reversals: spring's work Σ Δq (T_s⁻ + T_s⁺)/2",
                 "reversals: gearbox-shaft friction T_c,l1 Σ abs(Δq)",
                 "reversals: gearbox loss Σ (C − 1) W")


def balance_table(problem) -> None:
    """Both readings: ``paper`` (net = ∫U I, which falls below the losses by the neglected-step term)
    and ``quasi_static`` (net = ∫U I + E_r, the reversal terms beside the losses)."""
    results = {name: energy_terms(problem, d, t, 256) | reversal_terms(problem, d, t, 256)
               for name, (d, t) in CASES.items()}
    names = list(CASES)
    print("| term [J], N = 256 | " + " | ".join(names) + " |")
    print("|---|" + "---:|" * len(names))
    for key in next(iter(results.values())):
        print(f"| {key} | " + " | ".join(f"{results[n][key]:.4e}" for n in names) + " |")
    nets, paper, quasi = [], [], []
    for n in names:
        t = results[n]
        net = t["net electrical energy ∫U I"]
        losses = sum(v for k, v in t.items() if k != "net electrical energy ∫U I" and not k.startswith(
            ("neglected", "reversals")))
        reversal = sum(t[k] for k in REVERSAL_ROWS)
        nets.append(net + reversal)
        paper.append(net - losses)
        quasi.append(net + reversal - losses - t[REVERSAL_ROWS[1]] - t[REVERSAL_ROWS[2]])
    print("| paper: net ∫U I − dissipations | " + " | ".join(f"{r:.4e}" for r in paper) + " |")
    print("| quasi_static: net ∫U I + E_r | " + " | ".join(f"{r:.4e}" for r in nets) + " |")
    print("| quasi_static: net − dissipations (residual) | " + " | ".join(f"{r:.1e}" for r in quasi) + " |")


def smooth_table(problem, n=256) -> None:
    metrics_fn, _ = period_functions(problem, 1, n, True)
    print("| case | widths (rad/s, W) | smooth energy_elec_J | vs plain rectangle rule of exact rows | vs exact metric |")
    print("|---|---:|---:|---:|---:|")
    for name, (design, task) in CASES.items():
        exact = so.evaluate(design, task, problem=problem, n_samples=n).metrics["energy_elec_J"]
        plain = so.time_series(design, task, problem=problem, n_samples=n)["elec_power_W"].sum() * task.period_s / n
        for width in (1e-1, 1e-2, 1e-3, 1e-4, 1e-5):
            value = float(np.asarray(metrics_fn(task.parameters(), design.model_variables(), [width, width]))[0, 0])
            print(f"| {name} | {width:.0e} | {value:.8f} | {abs(value / plain - 1):.1e} | {abs(value / exact - 1):.1e} |")


def main() -> None:
    problem = so.load_problem()
    print("## Convergence of energy_elec_J with the number of samples\n")
    convergence_table(problem)
    print("\n## Energy balance over one period\n")
    balance_table(problem)
    print("\n## Smooth model against the exact one\n")
    smooth_table(problem)


if __name__ == "__main__":
    main()
