"""Shared fixtures: the built-in default problem, a loss-free variant of it, and a fresh compile cache."""

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")  # figures to files, as the command line draws them

import spring_opt as so


@pytest.fixture(scope="session")
def problem() -> so.Problem:
    """The built-in default, beckerle2017 (Table I of the paper plus the maxon DCX 35 L)."""
    return so.load_problem()


@pytest.fixture(scope="session")
def frictionless(problem) -> so.Problem:
    """The default with every friction term zero (Coulomb, viscous, motor no-load current)."""
    return problem.replace(T_c_l1_Nm=0.0, T_c_l2_Nm=0.0, nu_l1_Nms_rad=0.0, nu_l2_Nms_rad=0.0,
                           I_nl_A=0.0)


@pytest.fixture(scope="session")
def lossless(frictionless) -> so.Problem:
    """Frictionless and with an ideal gearbox (η_tr = 1, so C = 1): the paper's linear analysis."""
    return frictionless.replace(eta_tr=1.0)


@pytest.fixture
def compile_cache(tmp_path, monkeypatch):
    """A fresh, empty compile cache of this test's own (SPRING_OPT_CACHE; the folder, not yet made), its
    warnings shown again, and the caches of looked-up Functions (compiled.register_cache) cleared
    before and after, since they hold lookups made in another folder; skipped without a C compiler."""
    import spring_opt.selection.select  # noqa: F401 - registers its caches, as optimise.design does
    from spring_opt.model import compiled

    monkeypatch.setenv("SPRING_OPT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(compiled, "_warned", set())
    if not compiled.enabled():
        pytest.skip("no C compiler")
    for clear in compiled._caches:
        clear()
    yield tmp_path / "cache"
    compiled.stop()
    for clear in compiled._caches:
        clear()
