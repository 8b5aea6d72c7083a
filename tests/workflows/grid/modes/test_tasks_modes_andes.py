"""``retrofit grid modes`` on a case read by ANDES (Kundur's two-area system): the no-control table against the
eigenvalues of the grid's own state matrix, Theorem 3.2's cascade (the retrofit loop's spectrum is the pre-existing
grid's together with the upstream block's), the task pickling, and the command line end to end."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

andes = pytest.importorskip("andes", reason="ANDES (the optional extra: pip install 'retrofit-control[andes]') is not "
                            "installed")  # fmt: skip

from retrofit_control.analysis.cascade import cascade  # noqa: E402
from retrofit_control.analysis.closed_loop import closed_loop  # noqa: E402
from retrofit_control.cli import main  # noqa: E402
from retrofit_control.envmodels.reduction import balanced_truncation  # noqa: E402
from retrofit_control.model.power.andes_case import AndesCase, load_andes_grid, split_andes_generator  # noqa: E402
from retrofit_control.synthesis.hinf import design_hinf  # noqa: E402
from retrofit_control.synthesis.retrofit import retrofit_controller  # noqa: E402
from retrofit_control.workflows.grid.modes import ModesConfig, grid_modes  # noqa: E402
from retrofit_control.workflows.grid.modes.tasks import tasks  # noqa: E402

N = 6


def _kundur() -> str:
    return andes.get_case("kundur/kundur_full.xlsx")


@pytest.fixture(scope="module")
def grid():
    return load_andes_grid(AndesCase(_kundur()))


@pytest.fixture(scope="module")
def results(grid):
    return grid_modes(grid, 1, n_modes=N)


def _least_damped(lam: np.ndarray, n: int) -> np.ndarray:
    osc = lam[lam.imag > 1e-6]
    return osc[np.argsort(-osc.real / np.abs(osc))][:n]


def test_no_control_table_is_the_spectrum_of_the_grids_own_state_matrix(grid, results):
    """Independent of the split: the eigenvalues of A = T⁻¹(f_x − f_y g_y⁻¹ g_x) of the whole DAE."""
    want = _least_damped(np.linalg.eigvals(grid.A), N)
    rows = results["loops"]["no control"]
    got = np.array([complex(*r["eigenvalue"]) for r in rows])
    assert len(rows) == N and np.allclose(got, want, rtol=1e-9)
    assert results["grid"] == "kundur_full" and results["generator_bus"] == 1
    assert results["states"] == {"subsystem": 12, "environment": grid.n_states - 12}
    names = {d["state"] for r in rows for d in r["dominant_states"]}
    assert names <= set(grid.x_names)  # the ANDES names of G's and Ḡ's states


def test_retrofit_loop_is_the_grid_and_the_upstream_block_theorem_3_2(grid, results):
    """The retrofit loop's eigenvalues are the grid's (kept to ~1e-9) and the upstream block's, nothing else; the
    table lists the least damped of numpy's eigenvalues of that loop."""
    split = split_andes_generator(grid, 1)
    G, E = split.subsystem, split.environment
    model = balanced_truncation(E, 8).model
    K = retrofit_controller(G, design_hinf(G, model, alpha=0.05), model)
    lam = np.linalg.eigvals(closed_loop(G, E, K).A)
    pre = np.linalg.eigvals(grid.A)
    up = np.linalg.eigvals(cascade(G, E, K).upstream.A)
    assert lam.size == pre.size + up.size

    def dist(a, b):
        return np.max(np.min(np.abs(a[:, None] - b[None, :]), axis=1) / np.maximum(1.0, np.abs(a)))

    assert dist(pre, lam) < 1e-8 and dist(up, lam) < 1e-6
    assert results["preexisting_kept"]["retrofit"] < 1e-8 < 1e-3 < results["preexisting_kept"]["simple"]
    got = np.array([complex(*r["eigenvalue"]) for r in results["loops"]["retrofit"]])
    assert np.allclose(got, _least_damped(lam, N), rtol=1e-7)


def test_the_task_pickles_without_the_andes_system(grid):
    """The split holds the ANDES System (it does not pickle); the task holds arrays and names only, and a loaded
    grid given as the source is named by its files."""
    plan = tasks(ModesConfig(grid, 1))
    (task,) = next(plan)
    again = pickle.loads(pickle.dumps(task))
    assert again.config.source == AndesCase(_kundur())
    assert np.array_equal(again.environment.A, task.environment.A)
    assert again.environment_names == tuple(grid.x_names[i] for i in split_andes_generator(grid, 1).environment_states)


@pytest.mark.slow
def test_cli_end_to_end_with_jobs_and_cache(tmp_path, capsys):
    case, out = _kundur(), tmp_path / "modes"
    base = ["grid", "modes", case, "--generator", "1", "--modes", "4", "--no-figures"]
    assert main([*base, "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["report.md", "results.json"]
    data = json.loads((out / "results.json").read_text())
    assert set(data["loops"]) == {"no control", "retrofit", "simple"} and data["preexisting_kept"]["retrofit"] < 1e-8
    assert "GENROU 1" in (out / "report.md").read_text()
    for k in (1, 2):  # two processes, then the same task from the cache
        assert main([*base, "--jobs", "2", "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / f"j{k}")]) == 0
        again = json.loads((tmp_path / f"j{k}" / "results.json").read_text())
        assert again["loops"] == data["loops"] and again["timing"]["cached_tasks"] == (k == 2)
    capsys.readouterr()
    assert main([*base[:4], "99", "--out", str(tmp_path / "x")]) == 2
    assert "no machine at bus 99" in capsys.readouterr().err and not (tmp_path / "x").exists()


@pytest.mark.slow
def test_cli_judges_a_controller_exported_from_the_case(tmp_path):
    """retrofit grid export CASE; retrofit design; retrofit grid modes CASE --controller: the designed controller
    keeps the grid's modes too (Theorem 3.2)."""
    case = _kundur()
    base = ["grid", "modes", case, "--generator", "1", "--modes", "4", "--no-figures"]
    assert main(["grid", "export", case, "--generator", "1", "--out", str(tmp_path / "case")]) == 0
    assert main(["design", str(tmp_path / "case" / "case.toml"), "--out", str(tmp_path / "design"), "--no-figures"]) == 0
    ctrl = tmp_path / "design" / "controller.npz"
    assert main([*base, "--controller", str(ctrl), "--out", str(tmp_path / "c")]) == 0
    given = json.loads((tmp_path / "c" / "results.json").read_text())
    assert set(given["loops"]) == {"no control", "controller"} and given["preexisting_kept"]["controller"] < 1e-7
