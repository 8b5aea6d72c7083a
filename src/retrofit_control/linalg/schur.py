"""Three-valued Schur stability of ``x[k+1] = Φ x[k]``: the discrete-time counterpart of
:func:`retrofit_control.linalg.verdicts.judge`, with the same honesty (stable, unstable, or undecided with
the reason; never a "stable" that rounding decided).

The matrix is given by its **increment** ``N = Φ − I``, formed without the cancellation of ``Φ − I`` (for a
sampled loop ``Φ − I = A Ψ``, ``Ψ = ∫₀^T e^{As} ds``; :mod:`retrofit_control.analysis.sampled`).  An
eigenvalue ν of N is the eigenvalue μ = 1 + ν of Φ, and the verdict is reached in two steps:

1. **Fast path** (double precision, a proven disk test): Gerschgorin's theorem in eigenvector coordinates
   (:func:`~retrofit_control.linalg.verdicts.eigenvalue_radii`) puts every eigenvalue of N in a disk of
   radius ``rᵢ`` around a computed νᵢ.  Every disk inside ``|1 + ν| < 1 − δ``: stable; a disk outside
   ``|1 + ν| > 1 + δ`` apart from every other disk: unstable (it holds exactly one eigenvalue); otherwise
   undecided.  The disks are those of every matrix within the entrywise ``error`` bound passed of the matrix
   given (for a sampled loop: the proven bound of its double-precision exponential and products,
   :mod:`retrofit_control.linalg.expm_enclosure`), carried through the null-mode deflation and the balancing
   entrywise, so they contain the exact increment's eigenvalues; δ = :data:`DATA_MARGIN`, the data's rounding,
   which decides no verdict on either path.
2. **Certified path**, for what the fast path leaves undecided: the increment in Arb ball arithmetic (for a
   sampled loop: the exponential itself, ``arb_mat.exp``, of the exact matrices given), deflated of the proven
   null modes in ball arithmetic, and Arb's verified eigenvalue enclosures (``acb_mat.eig``), at escalating
   precision; ``|1 + ν|`` is bounded from both sides.  What that cannot place inside or outside the unit
   circle by more than :data:`DATA_MARGIN` (the data's rounding) stays "undecided", with the enclosure.

The null mode of a momentum-conserving network (θ = 1, θ̇ = 0: an eigenvalue μ = 1, which z cannot see) is
set aside exactly as in continuous time: a vector proven by
:func:`~retrofit_control.linalg.null_modes.verify_null_mode` on N (``N v = 0`` within the row-relative
tolerance of the data's rounding) is deflated (:func:`~retrofit_control.linalg.null_modes.deflate`) and the
rest of the spectrum is judged.

The verdict's ``max_real`` is ``ln ρ``, ρ the spectral radius of what was judged (a growth rate per step:
negative exactly when stable; divide by the sample time for the continuous-time equivalent), and ``worst``
the eigenvalue μ of Φ with ``|μ| = ρ``.

References
----------
T. Chen and B. A. Francis, *Optimal Sampled-Data Control Systems*, Springer, 1995 (Section 8.2: the
sampled-data loop is internally stable iff its discretization at the sampling instants is Schur).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.null_modes import as_modes, deflate_with_error, deflated_bound, eigendecomposition
from retrofit_control.linalg.scaling import balanced
from retrofit_control.linalg.verdicts import StabilityVerdict, eigenvalue_radii

#: Distance from the unit circle under which no path decides the verdict (the fast path leaves it to the
#: certified path, ``|μ| + r < 1 − δ``: stable, ``|μ| − r > 1 + δ``: unstable; the certified path leaves it
#: undecided): the data's rounding (about 4500 ulps of 1; the stored Φ's entries near 1 are known to an ulp),
#: which must not decide.
DATA_MARGIN = 1e-12
#: Precisions (bits) of the certified path, tried in turn.
PRECISIONS = (64, 128, 256)
#: Largest matrix the certified path takes; beyond, what the fast path leaves is "undecided" at once (measured: the
#: paper network's 112-state sampled loop takes seconds; the 68-bus loop at generator 9, 142 states, took 290 s
#: at Ts = 3 s under ZOH and still could not enclose the eigenvalues).
CERTIFIED_MAX_STATES = 120


def _log(x: float) -> float:
    return float(np.log(x)) if x > 0 else -np.inf


def _fmt(z: complex) -> str:
    return f"{z.real:.6g}{z.imag:+.6g}j"


@blas_pinned
def fast_schur_verdict(N: np.ndarray, *, extra: np.ndarray | None = None) -> StabilityVerdict:
    """The double-precision disk test of ``Φ = I + N`` (:func:`eigenvalue_radii` on N).

    Parameters
    ----------
    N : numpy.ndarray
        ``Φ − I`` (real, square).
    extra : numpy.ndarray, optional
        Entrywise bound of an error already in ``N`` (of the exponential, of a deflation formed in floating
        point): the disks then hold the eigenvalues of every matrix within it.

    Returns
    -------
    StabilityVerdict
        ``max_real`` = ln ρ; "undecided" when a disk reaches within :data:`DATA_MARGIN` of the unit circle.
    """
    n = N.shape[0]
    if n == 0:
        return StabilityVerdict("stable", -np.inf, -np.inf, "no state")
    dec = eigendecomposition(N)
    if dec is None:
        return StabilityVerdict("undecided", np.nan, reason="the eigendecomposition failed in double precision")
    lam, V, W = dec
    r = eigenvalue_radii(N, lam, V, W, extra)
    mu = 1.0 + lam
    mod = np.abs(mu)
    i = int(np.argmax(mod))
    lr, worst = _log(float(mod[i])), complex(mu[i])
    top = mod + r
    if np.all(top < 1.0 - DATA_MARGIN):
        return StabilityVerdict("stable", lr, _log(float(np.max(top))),
                                f"double-precision eigenvalues with verified radii ≤ {float(np.max(r)):.2g}: spectral "
                                f"radius ≤ {float(np.max(top)):.15g} < 1", worst=worst)
    for j in np.flatnonzero(mod - r > 1.0 + DATA_MARGIN):
        d = np.abs(lam - lam[j]) - r - r[j]
        d[j] = np.inf
        if np.all(d > 0):
            return StabilityVerdict("unstable", lr, reason=f"eigenvalue {_fmt(mu[j])} (|μ| = {mod[j]:.15g}, verified "
                                    f"radius {r[j]:.2g}) is outside the unit circle", worst=worst)
    near = np.flatnonzero(np.abs(mod - 1.0) <= r + DATA_MARGIN)
    return StabilityVerdict("undecided", lr, reason=f"{max(near.size, 1)} eigenvalue(s) within their error radius "
                            f"(up to {float(np.max(r)):.2g}) and the margin {DATA_MARGIN:g} of the unit circle",
                            worst=worst)


def _ball_deflated(M, modes):
    """``M[~k, ~k] − v[~k] M[k, ~k]`` per mode, in ball arithmetic (``M`` an ``arb_mat``)."""
    import flint

    for m in modes:
        n = M.nrows()
        k, v = m.index, m.vector
        idx = [i for i in range(n) if i != k]
        D = flint.arb_mat(n - 1, n - 1)
        for a, i in enumerate(idx):
            vi = flint.arb(float(v[i]))
            for b, j in enumerate(idx):
                D[a, b] = M[i, j] - vi * M[k, j] if v[i] != 0 else M[i, j]
        M = D
    return M


def certified_schur_verdict(
    N: np.ndarray, *, null_mode=None, exact: Callable[[int], object] | None = None
) -> StabilityVerdict:
    """The verdict from Arb's verified eigenvalue enclosures of the increment ``N`` (deflated in ball arithmetic).

    Parameters
    ----------
    N : numpy.ndarray
        ``Φ − I`` in double precision (taken as exact when ``exact`` is not given).
    null_mode : NullMode or sequence of NullMode, optional
        Proven null modes of N, deflated in ball arithmetic.
    exact : callable, optional
        ``exact(prec)`` → an ``flint.arb_mat`` enclosing the exact increment at ``prec`` bits (for a sampled
        loop: formed from the ball-arithmetic exponential), or ``None`` when it cannot be formed.

    Returns
    -------
    StabilityVerdict
        ``certified=True``; "undecided" (with the enclosure) when no precision tried places every eigenvalue
        inside or outside the unit circle.
    """
    import flint

    from retrofit_control.linalg.flint import _arb_matrix, _float_down, _float_up

    modes = as_modes(null_mode)
    hidden = np.array([1.0 + m.eigenvalue for m in modes], dtype=complex)
    n = N.shape[0] - len(modes)
    if n <= 0:
        return StabilityVerdict("stable", -np.inf, -np.inf, "no state besides the null modes", True, hidden)
    if N.shape[0] > CERTIFIED_MAX_STATES:
        return StabilityVerdict("undecided", np.nan, reason=f"{N.shape[0]} states: beyond the certified path's "
                                f"{CERTIFIED_MAX_STATES}", certified=True, hidden=hidden)
    old = flint.ctx.prec
    last = "ball arithmetic could not enclose the eigenvalues"
    try:
        for prec in PRECISIONS:
            flint.ctx.prec = prec
            M = exact(prec) if exact is not None else _arb_matrix(N)
            if M is None:
                return StabilityVerdict("undecided", np.nan, reason="the exact increment could not be formed in ball "
                                        "arithmetic", certified=True, hidden=hidden)
            C = flint.acb_mat(_ball_deflated(M, modes))
            try:
                E = C.eig()
            except (ValueError, ArithmeticError):
                try:
                    E = C.eig(multiple=True)
                except (ValueError, ArithmeticError):
                    continue
            mods = [abs(1 + z) for z in E]
            up = np.array([_float_up(m.mid() + m.rad()) for m in mods])
            lo = np.array([_float_down(m.mid() - m.rad()) for m in mods])
            mid = float(np.max([float(m.mid()) for m in mods]))
            how = f"verified enclosures (acb_mat.eig, {prec} bits)"
            if np.all(up < 1.0 - DATA_MARGIN):
                return StabilityVerdict("stable", _log(mid), _log(float(np.max(up))),
                                        f"{how}: every |μ| ≤ {float(np.max(up)):.9g} < 1", True, hidden)
            if np.any(lo > 1.0 + DATA_MARGIN):
                return StabilityVerdict("unstable", _log(mid), reason=f"{how}: an eigenvalue has |μ| ≥ "
                                        f"{float(np.max(lo)):.9g} > 1", certified=True, hidden=hidden)
            k = int(np.argmax(up))
            last = (f"{how}: an eigenvalue's modulus is only known to lie in [{lo[k]:.15g}, {up[k]:.15g}], within "
                    f"{DATA_MARGIN:g} of 1 (on the unit circle within the data's rounding)")
            if lo[k] > 1.0 - DATA_MARGIN and up[k] < 1.0 + DATA_MARGIN:
                break  # more precision cannot move it off the circle
    finally:
        flint.ctx.prec = old
    return StabilityVerdict("undecided", np.nan, reason=last, certified=True, hidden=hidden)


@blas_pinned
def schur_judge(
    N: np.ndarray, *, null_mode=None, exact: Callable[[int], object] | None = None,
    error: float | np.ndarray | None = 0.0,
) -> StabilityVerdict:
    """Three-valued Schur stability of ``Φ = I + N``: the fast disk test, the certified path where it cannot decide.

    Parameters
    ----------
    N : numpy.ndarray
        ``Φ − I`` (real, square), formed without cancellation where possible.
    null_mode : NullMode or sequence of NullMode, optional
        Proven null modes of N (eigenvalue μ = 1 of Φ, e.g. by
        :func:`~retrofit_control.linalg.null_modes.extended_null_modes`), set aside.
    exact : callable, optional
        ``exact(prec)`` → an ``flint.arb_mat`` enclosing the exact N, for the certified path
        (:func:`certified_schur_verdict`); without it the matrix as given is taken as exact.
    error : float or numpy.ndarray
        A bound of the error already in ``N``, entrywise (a matrix of N's shape, e.g. the proven bound of a
        double-precision matrix exponential, ``SampledLoop.error`` of :mod:`retrofit_control.analysis.sampled`) or
        the same for every entry (a number), carried through the deflation and the balancing, entry by entry,
        into the fast path's radii (:func:`eigenvalue_radii`), so that the eigenvectors' conditioning counts.

    Returns
    -------
    StabilityVerdict
        ``max_real`` is ``ln ρ`` (negative exactly when stable), ``worst`` an eigenvalue μ of Φ of largest
        modulus, ``hidden`` the null modes' μ (≈ 1).

    Examples
    --------
    >>> import numpy as np
    >>> schur_judge(np.array([[-0.5]])).status, schur_judge(np.array([[-2.5]])).status
    ('stable', 'unstable')
    """
    N = np.asarray(N, dtype=float)
    modes = as_modes(null_mode)
    hidden = np.array([1.0 + m.eigenvalue for m in modes], dtype=complex)
    if modes:
        Nd, err = deflate_with_error(N, modes)
    else:
        Nd, err = N, None
    given = np.broadcast_to(np.asarray(0.0 if error is None else error, dtype=float), N.shape)
    if np.any(given != 0):  # the given error, through each deflation: E[~k, ~k] + |v[~k]| E[k, ~k]
        E = deflated_bound(np.array(given), modes)
        err = E if err is None else err + E
    Nb, _, _, d = balanced(Nd)
    if d is not None and err is not None:
        err = err * (d[None, :] / d[:, None])
    v = fast_schur_verdict(Nb, extra=err)
    note = f"; {len(modes)} null mode(s) θ = 1 (μ = 1) set aside (proven)" if modes else ""
    if v.status != "undecided":
        return StabilityVerdict(v.status, v.max_real, v.upper, v.reason + note, False, hidden, v.worst, modes)
    c = certified_schur_verdict(N, null_mode=modes, exact=exact)
    reason = f"{c.reason} (the double-precision path: {v.reason}){note}"
    return StabilityVerdict(c.status, v.max_real if np.isfinite(v.max_real) else c.max_real, c.upper, reason, True,
                            hidden, v.worst, modes)


def zoh_loop_ball(A0: np.ndarray, Bu: np.ndarray, M: np.ndarray, controller: tuple, sample_time: float):
    """The increment ``Φ_cl − I`` of a sampled-data loop in ball arithmetic (at the current ``flint.ctx.prec``).

    ``Φ = e^{A₀Ts}`` and ``Ψ = ∫₀^Ts e^{A₀s} ds`` from Arb's enclosure of the exponential of
    ``[[A₀, I], [0, 0]] Ts`` (``arb_mat.exp``), then ``[[Φ − I + Ψ B_u D_K M, Ψ B_u C_K], [B_K M, A_K − I]]``,
    every matrix given taken as exact.

    Parameters
    ----------
    A0 : numpy.ndarray
        The continuous plant's state matrix (n₀ × n₀).
    Bu : numpy.ndarray
        Its input matrix (u).
    M : numpy.ndarray
        The sampled measurement (y, w, v) as a function of the plant's state.
    controller : tuple of numpy.ndarray
        The discrete controller's ``(A_K, B_K, C_K, D_K)``.
    sample_time : float
        Ts.

    Returns
    -------
    flint.arb_mat
    """
    import flint

    from retrofit_control.linalg.flint import _arb_matrix

    Ak, Bk, Ck, Dk = (np.asarray(X, dtype=float) for X in controller)
    n0, nk = A0.shape[0], Ak.shape[0]
    aug = np.block([[A0, np.eye(n0)], [np.zeros((n0, 2 * n0))]])
    E = (_arb_matrix(aug) * flint.arb(float(sample_time))).exp()
    N0 = flint.arb_mat(n0, n0)
    Psi = flint.arb_mat(n0, n0)
    for i in range(n0):
        for j in range(n0):
            N0[i, j] = E[i, j] - (1 if i == j else 0)
            Psi[i, j] = E[i, n0 + j]
    Gam = Psi * _arb_matrix(Bu)
    Ma, Aa, Ba, Ca, Da = (_arb_matrix(X) for X in (M, Ak, Bk, Ck, Dk))
    top_l = N0 + Gam * Da * Ma
    out = flint.arb_mat(n0 + nk, n0 + nk)
    top_r = Gam * Ca if nk else None
    bot_l = Ba * Ma if nk else None
    for i in range(n0):
        for j in range(n0):
            out[i, j] = top_l[i, j]
        for j in range(nk):
            out[i, n0 + j] = top_r[i, j]
    for i in range(nk):
        for j in range(n0):
            out[n0 + i, j] = bot_l[i, j]
        for j in range(nk):
            out[n0 + i, n0 + j] = Aa[i, j] - (1 if i == j else 0)
    return out


__all__ = ["CERTIFIED_MAX_STATES", "DATA_MARGIN", "PRECISIONS", "certified_schur_verdict",
           "fast_schur_verdict", "schur_judge", "zoh_loop_ball"]
