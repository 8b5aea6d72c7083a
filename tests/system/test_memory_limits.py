"""Memory (issue 12, class 6): sizes are checked before anything is allocated, a job that cannot fit is refused
with one line estimating its memory, long records are processed in blocks, and arrays of an input file
that are not used are never read.  Low-memory cases run in a subprocess under ``resource.setrlimit(RLIMIT_AS)``."""

from __future__ import annotations

import resource
import subprocess
import sys
import time
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

import retrofit_control as rc
from case_files import small_network, subsystem_arrays
from identification_cases import random_env, sampled_response
from retrofit_control.errors import ResourceLimitError
from retrofit_control.files.matrices import load_matrices
from retrofit_control.linalg import resources


def _cli(argv, *, limit_mb: int | None = None, timeout: float = 600) -> subprocess.CompletedProcess:
    def limit():
        if limit_mb is not None:
            resource.setrlimit(resource.RLIMIT_AS, (limit_mb << 20, limit_mb << 20))

    return subprocess.run([sys.executable, "-m", "retrofit_control.cli", *map(str, argv)], capture_output=True,
                          text=True, preexec_fn=limit, timeout=timeout)


def _one_line(r: subprocess.CompletedProcess, code: int, *words: str) -> str:
    lines = r.stderr.strip().splitlines()
    assert r.returncode == code, r.stderr
    assert len(lines) == 1 and "Traceback" not in r.stderr and "MemoryError" not in r.stderr, r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def _add_zero_member(path: Path, name: str, *shape: int) -> None:
    """Append a float64 array of zeros to an .npz, streamed (a small file that decompresses to 8·size bytes)."""
    with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as zf, zf.open(f"{name}.npy", "w",
                                                                                     force_zip64=True) as fp:
        np.lib.format.write_array_header_1_0(fp, {"descr": "<f8", "fortran_order": False, "shape": shape})
        block = bytes(8 << 20)
        left = 8 * int(np.prod(shape))
        while left:
            k = min(left, len(block))
            fp.write(block[:k])
            left -= k


def _data(path: Path, samples: int, seed: int = 0) -> Path:
    env = random_env(seed)
    w = np.random.default_rng(seed).standard_normal((samples, 3))
    np.savez(path, w=w, v=sampled_response(env, w, 0.1, "foh"), dt=0.1)
    return path


@pytest.mark.parametrize("n", [5000, pytest.param(20000, marks=pytest.mark.slow)])
def test_a_huge_subsystem_is_refused_before_it_is_read(tmp_path, n):
    """The issue's 20000 × 20000 subsystem (3.2 GB of zeros in a 3 MB file; 5000 states in the fast suite)."""
    np.savez_compressed(tmp_path / "sub.npz", B=np.zeros((n, 1)), L=np.zeros((n, 1)), W=np.zeros((n, 1)),
                        Gamma=np.zeros((1, n)), S=np.zeros((1, n)), C=np.zeros((1, n)))
    _add_zero_member(tmp_path / "sub.npz", "A", n, n)
    (tmp_path / "case.toml").write_text('[subsystem]\nfile = "sub.npz"\n[model]\nkind = "none"\n')
    t0 = time.perf_counter()
    r = _cli(["design", tmp_path / "case.toml", "--out", tmp_path / "o"], limit_mb=1500)
    line = _one_line(r, 2, "sub.npz", f"{n}-state subsystem", "needs about", "available")
    assert "fewer states" in line and time.perf_counter() - t0 < 30 and not (tmp_path / "o").exists()


def test_the_synthesis_api_refuses_before_allocating(monkeypatch):
    monkeypatch.setattr(resources, "available_memory", lambda: 20e6)
    g = small_network()
    big = rc.Subsystem(**{**subsystem_arrays(g.subsystem), "A": -np.eye(300)[:4, :4]})  # 4 states: fits
    rc.design_hinf(big, None)
    G = rc.paper_network(1.0).subsystem
    E = rc.paper_network(1.0).environment
    with pytest.raises(ResourceLimitError, match=r"design_hinf: the synthesis for a 72-state design model G⁺ needs about"):
        rc.design_hinf(G, E)  # G⁺ with the full 60-state environment: 72 states


@pytest.mark.slow
@pytest.mark.parametrize("method", ["n4sid"])
def test_identification_that_cannot_fit_is_refused_under_a_memory_limit(tmp_path, method):
    data = _data(tmp_path / "long.npz", 300_000)
    r = _cli(["identify", data, "--order", "4", "--method", method, "--out", tmp_path / "m.npz"], limit_mb=1200)
    line = _one_line(r, 2, f"identification ({method}) of 300000 samples", "needs about", "available")
    assert "method 'era'" in line and not (tmp_path / "m.npz").exists()


@pytest.mark.parametrize("size", [100_000_000, pytest.param(200_000_000, marks=pytest.mark.slow)])
def test_unused_arrays_are_never_read_under_a_memory_limit(tmp_path, size):
    """The issue's case: a small file whose ignored array decompresses to 1.6 GB (0.8 GB in the fast suite)."""
    data = _data(tmp_path / "data.npz", 400)
    _add_zero_member(data, "ignored", size)
    assert data.stat().st_size < 5e6
    r = _cli(["identify", data, "--order", "2", "--out", tmp_path / "m.npz"], limit_mb=1000)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "m.npz").exists()


def test_the_matrix_reader_reads_only_the_arrays_asked_for(tmp_path):
    arrays = subsystem_arrays(small_network().subsystem)
    np.savez(tmp_path / "sub.npz", **arrays)
    _add_zero_member(tmp_path / "sub.npz", "notes", 20_000_000)  # 160 MB when read
    tracemalloc.start()
    try:
        mats = load_matrices(tmp_path / "sub.npz", ("A", "B", "L", "W", "Gamma", "S", "C"))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert set(mats) == set(arrays) and peak < 10e6


def test_a_matrix_too_large_for_memory_is_refused_from_its_header(tmp_path, monkeypatch):
    np.savez(tmp_path / "sub.npz", **subsystem_arrays(small_network().subsystem))
    _add_zero_member(tmp_path / "sub.npz", "extra", 10_000_000)
    monkeypatch.setattr(resources, "available_memory", lambda: 50e6)
    with pytest.raises(ResourceLimitError, match=r"sub.npz: reading arrays A, extra needs about 160.0 MB"):
        load_matrices(tmp_path / "sub.npz", ("A",), optional=("extra",))


@pytest.mark.slow
def test_a_long_record_is_identified_in_blocks_under_a_memory_limit(tmp_path):
    """3·10⁵ samples (the unchunked ARX regressor alone would be 440 MB, its SVD three times that) in 1.2 GB."""
    data = _data(tmp_path / "long.npz", 300_000, seed=2)
    r = _cli(["identify", data, "--order", "4", "--rcond", "1e-10", "--out", tmp_path / "m.npz"], limit_mb=1200)
    assert r.returncode == 0, r.stderr
    from identification_cases import tf_rel_error
    from retrofit_control.files.identification import load_model

    assert tf_rel_error(random_env(2), load_model(tmp_path / "m.npz")) < 1e-6


def test_blocked_and_whole_arx_fits_agree(monkeypatch):
    """The streaming QR path of the ARX fit (long records) gives the whole-matrix path's Markov parameters."""
    from retrofit_control.envmodels.identification import arx_markov, as_experiments, era

    env = random_env(9)
    w = np.random.default_rng(10).standard_normal((3000, 3))
    exps, _ = as_experiments(w, sampled_response(env, w, 0.1, "foh"), 0.1)
    whole = arx_markov(exps, 10, 20, rcond=1e-10)
    monkeypatch.setattr(era, "CHUNK_ENTRIES", 5000)
    blocked = arx_markov(exps, 10, 20, rcond=1e-10)
    assert np.max(np.abs(blocked - whole)) <= 1e-8 * np.max(np.abs(whole))


def test_blocked_and_whole_initial_state_fits_agree(monkeypatch):
    from retrofit_control.envmodels.identification import simulate_environment, validation

    env = random_env(11)
    w = np.random.default_rng(12).standard_normal((2000, 3))
    v = sampled_response(env, w, 0.1, "foh") + 0.3
    whole = simulate_environment(env, w, 0.1, v=v)
    monkeypatch.setattr(validation, "CHUNK_ENTRIES", 500)
    blocked = simulate_environment(env, w, 0.1, v=v)
    assert np.max(np.abs(blocked - whole)) <= 1e-8 * np.max(np.abs(whole))
