"""The kernel posterior of the environment as an ensemble of environments on bases of its mean's modes.

The kernel-regularized impulse-response estimate of v − D₀w
(:func:`~retrofit_control.envmodels.identification.kernel.kernel_impulse_response`, TC kernel, hyperparameters
and noise variance by marginal likelihood; Chen, Ohlsson and Ljung, Automatica 48(8), 2012) has a Gaussian
posterior.  :func:`kernel_ensemble` makes a *structured* ensemble of it (:class:`KernelEnsemble`): the posterior
mean is realized by ERA (:func:`era_markov`) at each basis order of :data:`BASIS_ORDERS` (when none is accepted,
of :data:`FALLBACK_BASIS_ORDERS`) whose realization is stable and, with the DC constraint the data support
(:data:`DC_Z`), gives an admissible pre-existing network G ∘ Ḡ (Definition 2.1); the poles (A, B) of each
accepted realization are a :class:`Basis`, and every posterior draw of the impulse response is projected on one
(C by least squares on the draw's Markov parameters, D = D₀; a linear map of a Gaussian, so the draws are the
posterior of the basis coefficients).  The draws keep the network's lightly damped modes where the data put them
instead of moving them at random across the stability boundary, which an ERA realization of every draw does.

:func:`~retrofit_control.workflows.identification_choice.identification_choice` predicts each candidate over
this ensemble; the names here are importable from :mod:`~retrofit_control.workflows.identification_choice` too.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from retrofit_control.analysis.ensemble_table import (
    PerformancePrediction,
    StandIn,
    frequency_grid,
    stand_in_table,
    verdict_counts,
)
from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.envmodels.identification import as_experiments
from retrofit_control.envmodels.identification.continuous import discrete_to_continuous
from retrofit_control.envmodels.identification.data import known_feedthrough
from retrofit_control.envmodels.identification.fir import least_squares_impulse_response
from retrofit_control.envmodels.identification.kernel import (
    KERNELS,
    KernelEstimate,
    default_horizon,
    kernel_impulse_response,
)
from retrofit_control.envmodels.identification.steady_state import (
    impose_dc_constraint,
    null_mode_constraint,
    null_mode_unavailable,
)
from retrofit_control.errors import IdentificationError, ParameterError, ResourceLimitError, RetrofitError
from retrofit_control.linalg.stability import spectral_abscissa
from retrofit_control.model.convert import as_subsystem
from retrofit_control.model.systems import Environment, Subsystem

#: Basis orders tried for the ensemble, largest first: stand-ins for the truth richer than the candidates they
#: judge (orders up to 12).
BASIS_ORDERS = (24, 20, 16, 12)
#: Smaller basis orders, tried only when no order of :data:`BASIS_ORDERS` is accepted (largest first): a basis
#: poorer than the candidates, whose structural error the stand-in's envelope carries, instead of no prediction.
FALLBACK_BASIS_ORDERS = (10, 8, 6, 4)
#: Settings of ``dc_constraint``: "auto" imposes momentum conservation when the posterior of the DC gain does
#: not reject zero row and column sums at :data:`DC_Z` standard deviations.
DC_CONSTRAINTS = ("auto", "auto-null", "momentum", "null", None)
DC_Z = 3.0




def era_markov(H: np.ndarray, order: int, rows: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kung's ERA on Markov parameters H (L + 1, dim v, dim w), H[0] = D: the balanced (Ad, Bd, C) of ``order``.

    The Hankel matrix of ``rows`` block rows and columns of H[1:], its thin SVD, Ad = Σ^(−1/2) Uᵀ H↑ V Σ^(−1/2)
    (Kung 1978; Juang and Pappa 1985).

    Parameters
    ----------
    H : numpy.ndarray
        Markov parameters, shape (L + 1, dim v, dim w); H[0] (the feedthrough) is not used.
    order : int
        The largest order; fewer where the Hankel matrix has fewer nonzero singular values (rtol 1e-12).
    rows : int
        Block rows (and columns) of the Hankel matrix (2 rows + 1 ≤ L).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        The discrete-time (Ad, Bd, C).

    Raises
    ------
    IdentificationError
        H[1:] is zero: no response of v to w.
    """
    q, m = H.shape[1], H.shape[2]
    H0 = np.block([[H[i + j + 1] for j in range(rows)] for i in range(rows)])
    H1 = np.block([[H[i + j + 2] for j in range(rows)] for i in range(rows)])
    U, s, Vt = sla.svd(H0, full_matrices=False, lapack_driver="gesvd")
    r = int(min(order, int(np.sum(s > s[0] * 1e-12)) if s.size and s[0] > 0 else 0))
    if r < 1:
        raise IdentificationError("the kernel posterior mean is zero: no response of v to w in the data")
    U, s, Vt = U[:, :r], s[:r], Vt[:r]
    si = 1.0 / np.sqrt(s)
    Ad = si[:, None] * (U.T @ H1 @ Vt.T) * si[None, :]
    return Ad, (np.sqrt(s)[:, None] * Vt)[:, :m], (U * np.sqrt(s)[None, :])[:q]


@dataclass(frozen=True, eq=False)
class Basis:
    """One basis of modes: the posterior mean's ERA realization at one order (see :class:`KernelEnsemble`).

    Attributes
    ----------
    order : int
        Discrete order (the continuous-time basis may have fewer states, see ``dropped``).
    Ad, Bd : numpy.ndarray
        The discrete poles and input map.
    A, B, T : numpy.ndarray
        The continuous-time equivalent under the hold: an environment is (A, B, C T, D₀).
    pinv : numpy.ndarray
        The least-squares map from Markov parameters (dim v × dim w·n_lags) to C.
    dropped : int
        Modes without a continuous-time equivalent removed.
    """

    order: int
    Ad: np.ndarray
    Bd: np.ndarray
    A: np.ndarray
    B: np.ndarray
    T: np.ndarray
    pinv: np.ndarray
    dropped: int = 0


@dataclass(frozen=True, eq=False)
class KernelEnsemble:
    """Posterior draws of the environment on bases of the posterior mean's modes (see the module docstring).

    Every accepted basis order (stable and admissible posterior mean) carries an equal share of the draws:
    the ensemble averages over the basis order, so that the spread of the prediction includes the error of
    the reduced structure and not only that of the coefficients on one basis.

    Attributes
    ----------
    estimate : KernelEstimate
        The kernel estimate of v − D₀w and its posterior.
    bases : tuple of Basis
        The accepted bases, largest order first.
    feedthrough : numpy.ndarray
        D₀.
    dc_constraint : str, NullModeConstraint or None
        ``"momentum"``, or the null-mode constraint, when imposed on every draw (and candidate).
    dc_test : dict
        The momentum test on the posterior of the DC gain (z-scores of the row and column sums), with the
        null-mode test under ``"null"`` and ``"auto-null"`` (key ``"null_mode"``).
    tried : list of dict
        The basis orders tried and why each was accepted or rejected.
    """

    estimate: KernelEstimate
    bases: tuple
    feedthrough: np.ndarray
    dc_constraint: str | None
    dc_test: dict
    tried: list

    @property
    def order(self) -> int:
        """The largest accepted basis order."""
        return int(self.bases[0].order)

    def environment(self, markov: np.ndarray, name: str, basis: int = 0) -> Environment:
        """The environment of one impulse response projected on a basis.

        Parameters
        ----------
        markov : numpy.ndarray
            Markov parameters, shape (n_lags + 1, dim v, dim w) (lag 0 is ignored: D = D₀).
        name : str
            Name of the environment.
        basis : int
            Index into :attr:`bases`.
        """
        bs = self.bases[int(basis)]
        L = self.estimate.n_lags
        Hd = np.concatenate([markov[k] for k in range(1, L + 1)], axis=1)  # dim v × dim w·L
        C = Hd @ bs.pinv
        E = Environment(bs.A, bs.B, C @ bs.T, self.feedthrough.copy(), name=name)
        return impose_dc_constraint(E, self.dc_constraint) if self.dc_constraint else E

    @property
    def mean(self) -> Environment:
        """The posterior mean projected on the largest basis."""
        return self.environment(self.estimate.markov, f"kernel posterior mean on the order-{self.order} basis")

    def stand_in(self, n: int, rng, omegas=None, *, tail: bool = True) -> StandIn:
        """The nonparametric stand-in for the truth: ``n`` posterior draws of the FIR, *not* projected on a basis.

        The model-error term of the prediction (:class:`~retrofit_control.analysis.ensemble_table.StandIn`):
        each draw h of the impulse response (lags 1 … n_lags, with its posterior covariance) gives the
        frequency response D₀ + Σₖ hₖ e^(−jωk·dt) / sinc²(ω·dt/2) (the first-order hold's response removed, as
        :func:`~retrofit_control.envmodels.identification.continuous.discrete_to_continuous` assumes).  The
        truncation at n_lags is itself uncertain (a lightly damped mode not decayed in the FIR window), so
        with ``tail`` each draw enters twice: truncated, and continued beyond n_lags by the impulse response of
        its own projection on the largest basis, C Ad^(k−1) Bd for k > n_lags, summed in closed form
        C Ad^L (zI − Ad)⁻¹ Bd z^(−L).  No DC constraint is imposed on the stand-in.

        Parameters
        ----------
        n : int
            Number of posterior draws (``2 n`` responses with ``tail``, when the largest basis gives a
            convergent continuation: its discrete poles inside the unit circle).
        rng : numpy.random.Generator or int
            Source of the draws.
        omegas : array_like, optional
            Frequencies (rad/s); default
            :func:`~retrofit_control.analysis.ensemble_table.frequency_grid` of the record's dt.
        tail : bool
            Add the basis-continued copy of every draw (skipped without a basis or a convergent one).

        Returns
        -------
        StandIn
            Its point: the estimate's own responses (truncated, and continued), for the basic bootstrap interval.
        """
        est = self.estimate
        dt, L = float(est.dt), int(est.n_lags)
        om = frequency_grid(dt) if omegas is None else np.asarray(omegas, dtype=float).ravel()
        H = np.concatenate([np.asarray(est.markov)[None], est.sample_markov(int(n), rng)])  # the point, then n draws
        base = self.fir_responses(H, om)
        hold = _hold_response(om, dt)
        parts, what = [base], "truncated at the last lag"
        bs = self.bases[0] if self.bases else None
        if tail and bs is not None and np.max(np.abs(np.linalg.eigvals(bs.Ad))) < 1.0:  # a convergent continuation
            r = bs.Ad.shape[0]
            z = np.exp(1j * om * dt)
            res = np.linalg.solve(z[:, None, None] * np.eye(r)[None] - bs.Ad[None],
                                  np.broadcast_to(bs.Bd.astype(complex), (om.size, *bs.Bd.shape)))  # fmt: skip
            res *= (z ** (-L) / hold)[:, None, None]
            AL = np.linalg.matrix_power(bs.Ad, L)
            Hd = np.concatenate([H[:, k] for k in range(1, L + 1)], axis=2)  # (n, q, m·L)
            C = Hd @ bs.pinv  # (n, q, r)
            parts.append(base + np.einsum("nqr,frm->nfqm", C @ AL, res))
            what += ", and continued by its projection on the order-" + str(bs.order) + " basis"
        return StandIn(omegas=om, responses=np.concatenate([x[1:] for x in parts]), point=np.stack([x[0] for x in parts]),
                       description=f"{int(n)} {_DRAWS.get(est.kernel, 'kernel FIR posterior')} draws ({L} lags, not "
                                   f"projected), each {what}")

    def fir_responses(self, markov: np.ndarray, omegas) -> np.ndarray:
        """D₀ + Σₖ hₖ e^(−jωk·dt) / sinc²(ω·dt/2) of each FIR in ``markov``: :meth:`stand_in`'s truncated responses.

        Parameters
        ----------
        markov : numpy.ndarray
            FIRs (N, n_lags + 1, dim v, dim w), e.g. ``estimate.markov[None]`` (the point estimate) or draws.
        omegas : array_like
            Frequencies (rad/s).

        Returns
        -------
        numpy.ndarray
            (N, frequencies, dim v, dim w), complex.
        """
        om = np.asarray(omegas, dtype=float).ravel()
        dt, L = float(self.estimate.dt), int(self.estimate.n_lags)
        zk = np.exp(-1j * np.outer(om, np.arange(1, L + 1)) * dt)  # (F, L)
        dyn = np.einsum("fl,nlqm->nfqm", zk, np.asarray(markov)[:, 1 : L + 1]) / _hold_response(om, dt)[None, :, None, None]
        return self.feedthrough[None, None].astype(complex) + dyn

    def environments(self, n: int, rng) -> list[Environment]:
        """``n`` environments from posterior draws of the impulse response, draw i on basis i mod (number of bases).

        Parameters
        ----------
        n : int
            Number of draws.
        rng : numpy.random.Generator or int
            Source of the draws.
        """
        draws = self.estimate.sample_markov(int(n), rng)
        k = len(self.bases)
        return [self.environment(H, f"posterior draw {i} (order-{self.bases[i % k].order} basis)", i % k)
                for i, H in enumerate(draws)]  # fmt: skip


#: What the stand-in's draws are, by ``KernelEstimate.kernel`` (any kernel: the kernel FIR posterior).
_DRAWS = {"least-squares": "least-squares FIR (sampling distribution)"}


def _reflected(Ad: np.ndarray) -> np.ndarray:
    """``Ad`` with every eigenvalue outside the unit circle moved to its mirror image 1/λ̄ (one on the circle stays, and
    the basis is rejected as before): a stable basis
    with the same resonance frequencies (the stable reflection; its magnitude response differs from the unstable
    one's by an all-pass factor only). The basis's C is fitted afterwards (:meth:`KernelEnsemble.environment`), so
    the projected response is the least-squares fit of each draw on the reflected modes."""
    lam, V = np.linalg.eig(Ad)
    bad = np.abs(lam) > 1.0
    if not np.any(bad):
        return Ad
    if not np.linalg.cond(V) <= REFLECT_MAX_CONDITION:  # (nearly) defective: left as it is, judged as before
        return Ad
    lam[bad] = 1.0 / np.conj(lam[bad])
    out = (V * lam[None, :]) @ np.linalg.inv(V)
    return np.ascontiguousarray(out.real)


#: Largest condition number of the eigenvector matrix for which :func:`_reflected` rebuilds the matrix from its
#: eigendecomposition (beyond it the rebuilt matrix would carry rounding of that size: the basis is left as it is).
REFLECT_MAX_CONDITION = 1e8


def _markov_basis(Ad: np.ndarray, Bd: np.ndarray, L: int) -> np.ndarray:
    """[Bd, Ad Bd, …, Ad^(L−1) Bd] (order × dim w·L): h_k = C Ad^(k−1) Bd is linear in C on it."""
    cols, X = [], Bd.copy()
    for _ in range(L):
        cols.append(X)
        X = Ad @ X
    return np.hstack(cols)


def _dc_draws(est: KernelEstimate, seed: int) -> np.ndarray | None:
    """Posterior draws of the FIR's DC gain D₀ + Σ_k h_k, shape (:data:`DC_DRAWS`, q, m), for the momentum and
    null-mode tests (both read the same draws); ``None`` when dim v ≠ dim w (neither test applies)."""
    q, m = est.shape
    if q != m:
        return None
    return est.sample_markov(DC_DRAWS, np.random.default_rng(seed)).sum(axis=1)  # lag 0 is D₀


#: Posterior draws of the DC gain behind the momentum and null-mode tests.
DC_DRAWS = 200


def _dc_test(G0: np.ndarray | None) -> dict:
    """Momentum test on the posterior draws ``G0`` of the FIR's DC gain (:func:`_dc_draws`): z-scores of their row
    and column sums."""
    if G0 is None:
        return {"applicable": False, "reason": "dim v ≠ dim w"}
    sums = np.concatenate([G0.sum(axis=1), G0.sum(axis=2)], axis=1)  # column sums, row sums
    mean, std = sums.mean(axis=0), sums.std(axis=0, ddof=1)
    z = np.abs(mean) / np.maximum(std, 1e-300)
    return {"applicable": True, "max_z": float(np.max(z)), "threshold": DC_Z, "consistent": bool(np.max(z) <= DC_Z),
            "relative_residual": float(np.max(np.abs(mean)) / max(float(np.max(np.abs(G0.mean(axis=0)))), 1e-300))}


def _null_mode_test(est: KernelEstimate, G, G0: np.ndarray | None, force: bool = False):
    """The null-mode constraint (:func:`~retrofit_control.envmodels.identification.steady_state.null_mode_constraint`)
    and its test on the posterior draws ``G0`` of the FIR's DC gain (:func:`_dc_draws`): z-scores of
    (I − G_wv(0) Ḡᵢ(0)) w₀ over the draws; the constraint when no z-score exceeds :data:`DC_Z` (or ``force``), else
    ``None``."""
    con = null_mode_constraint(G, est.markov.sum(axis=0)) if G0 is not None else None
    if con is None:
        why = null_mode_unavailable(G) or "z sees every equilibrium of G (no null mode it could keep)"
        return None, {"applicable": False, "reason": why}
    t = con.w0[None, :] - np.einsum("ij,njk,k->ni", con.gwv, G0, con.w0)
    mean, std = t.mean(axis=0), t.std(axis=0, ddof=1)
    z = np.abs(mean) / np.maximum(std, 1e-300)
    ok = bool(np.max(z) <= DC_Z)
    info = {"applicable": True, "w0": con.w0.tolist(), "max_z": float(np.max(z)), "threshold": DC_Z,
            "consistent": ok, "forced": bool(force)}
    return (con if ok or force else None), info


def kernel_ensemble(w, v, dt: float, *, feedthrough=None, subsystem: Subsystem | None = None, kernel: str = "tc",
                    n_lags: int | None = None, basis_orders=BASIS_ORDERS, max_order: int | None = None,
                    dc_constraint: str | None = "auto", hold: str = "foh", seed: int = 0,
                    estimate: KernelEstimate | None = None, reflect: bool = True,
                    fallback_orders=FALLBACK_BASIS_ORDERS) -> KernelEnsemble:  # fmt: skip
    """The kernel posterior of v − D₀w and its ensemble on a basis of the posterior mean's modes.

    A basis order of ``basis_orders`` (at most ``max_order``) is accepted when the ERA realization of the
    posterior mean (its unstable eigenvalues reflected into the unit circle, ``reflect``) is stable in continuous
    time and, when ``subsystem`` is given, makes the pre-existing
    network G ∘ Ḡ_mean proven stable (the truth is admissible, Definition 2.1, so a basis that cannot carry an
    admissible posterior mean is rejected); every accepted order is a basis of the ensemble.  Decided from
    the data and G alone.

    Parameters
    ----------
    w, v : array_like or list of array_like
        Records (N, dim w), (N, dim v), or lists for several experiments.
    dt : float
        Sample time (s).
    feedthrough : array, optional
        The known D₀ (default zero).
    subsystem : Subsystem, optional
        G, for the admissibility of the posterior mean.
    kernel : {"tc", "dc", "ss"}
        Prior of the estimate.
    n_lags : int, optional
        FIR length in samples (default the estimator's, 30 s).
    basis_orders : sequence of int
        Basis orders tried, largest first.
    max_order : int, optional
        Cap of the basis order (the cap itself when no order of ``basis_orders`` is below it).
    dc_constraint : {"auto", "auto-null", "momentum", "null", None}
        ``"auto"``: momentum conservation when the posterior of the FIR's DC gain is consistent with zero row
        and column sums (:data:`DC_Z` standard deviations); ``"momentum"``: always; ``None``: never.
        ``"null"`` (needs ``subsystem``): the pre-existing network's null mode, I − G_wv(0) Ḡ(0) singular, on every
        draw and candidate (:func:`~retrofit_control.envmodels.identification.steady_state.null_mode_constraint`,
        w₀ from the posterior mean's DC gain; its test in ``dc_test["null_mode"]``); ``"auto-null"``: as ``"auto"``,
        and where momentum is rejected the null mode when its test does not reject it at :data:`DC_Z` (the default of
        :func:`~retrofit_control.workflows.identification_choice.identification_choice`, not of this one).  (Imposing
        momentum whenever it makes the posterior mean admissible was tried and rejected: on the 68-bus split at
        generator 9, whose w = (δ, E) does not conserve momentum, it gave confident, wrong predictions and a
        choice 1.135 times worse than no control.)
    hold : {"foh", "zoh"}
        Intersample behaviour for the continuous-time conversion.
    seed : int
        Seed of the draws of the DC tests.
    estimate : KernelEstimate, optional
        An estimate already made from these records (skips the estimation).
    reflect : bool
        Reflect the eigenvalues of a basis's discrete-time realization that lie outside the unit circle to 1/λ̄
        before the basis is judged (default; ``False``: such a basis is rejected, the rule before).
    fallback_orders : sequence of int
        Tried, largest first, only when no order of ``basis_orders`` is accepted, those below every order tried and
        at most ``max_order``; marked ``"fallback": True`` in ``tried``.  ``()``: none (the rule before 2026-12-25).

    Returns
    -------
    KernelEnsemble

    Raises
    ------
    ParameterError
        Unknown kernel or ``dc_constraint``.
    IdentificationError
        No basis order gives a stable (and admissible) posterior mean.
    """
    if kernel not in KERNELS:
        raise ParameterError(f"kernel must be one of {', '.join(KERNELS)}, got {kernel!r}")
    if dc_constraint not in DC_CONSTRAINTS:
        raise ParameterError(f"dc_constraint must be one of {DC_CONSTRAINTS}, got {dc_constraint!r}")
    if dc_constraint in ("null", "auto-null") and subsystem is None:
        raise ParameterError(f"dc_constraint={dc_constraint!r} needs the subsystem (its DC gain from v to w)")
    if dc_constraint == "null" and (why := null_mode_unavailable(as_subsystem(subsystem))) is not None:
        raise ParameterError(f"dc_constraint='null': {why}; use 'auto' or None")
    if not isinstance(reflect, bool):
        raise ParameterError(f"reflect must be True or False, got {reflect!r}")
    fallback_orders = _orders(fallback_orders, "fallback_orders")
    exps, dt = as_experiments(w, v, dt)
    D0 = known_feedthrough(exps, feedthrough)
    est = estimate if estimate is not None else kernel_impulse_response(
        [a for a, _ in exps], [b for _, b in exps], dt, kernel=kernel, n_lags=n_lags, feedthrough=D0)
    dc_draws = _dc_draws(est, seed)
    test = _dc_test(dc_draws)
    G = as_subsystem(subsystem) if subsystem is not None else None
    if dc_constraint in ("auto", "auto-null"):
        dcc = "momentum" if test.get("consistent") else None
        if dcc is None and dc_constraint == "auto-null" and G is not None:
            dcc, test["null_mode"] = _null_mode_test(est, G, dc_draws)
    elif dc_constraint == "null":
        dcc, test["null_mode"] = _null_mode_test(est, G, dc_draws, force=True)
        if dcc is None:
            raise ParameterError(f"dc_constraint='null': {test['null_mode']['reason']}; use 'auto' or None")
    else:
        dcc = dc_constraint
    if dcc == "momentum" and D0.shape[0] != D0.shape[1]:
        raise ParameterError("dc_constraint='momentum' needs as many v as w signals; use None")
    bases, tried = _bases(est, G, basis_orders, max_order, dcc, hold, D0, test, reflect)
    below = min(t["order"] for t in tried) if tried else 0
    fallback = tuple(r for r in fallback_orders if r < below and (max_order is None or r <= int(max_order)))
    if not bases and fallback:
        bases, more = _bases(est, G, fallback, None, dcc, hold, D0, test, reflect)
        tried += [{**t, "fallback": True} for t in more]
    if not bases:
        raise IdentificationError(
            "no basis order gives a stable" + (" and admissible" if G is not None else "") + " posterior mean ("
            + "; ".join(f"{t['order']}: {t['reason']}" for t in tried) + "); record longer or with more excitation"
        )
    return KernelEnsemble(estimate=est, bases=tuple(bases), feedthrough=D0, dc_constraint=dcc, dc_test=test,
                          tried=tried)


def no_control_prediction(w, v, dt: float, subsystem, *, feedthrough=None, n_lags: int | None = None,
                          n_draws: int = 100, level: float = 0.9, seed: int = 0,
                          estimate: KernelEstimate | None = None) -> PerformancePrediction | None:
    """The pre-existing network's ‖T_zd‖∞ predicted by the least-squares stand-in alone, where there is no basis.

    Without a basis (:func:`kernel_ensemble` raises) no candidate can be judged, but the pre-existing network is
    admissible by assumption (Definition 2.1): ``n_draws`` least-squares FIR draws (seed + 1, as the choice's
    stand-in; :meth:`KernelEnsemble.fir_responses`, truncated) close the loop of G on the frequency grid
    (:func:`~retrofit_control.analysis.ensemble_table.response_table`; not certified).  On short noisy records the
    noise raises every draw's peak and the interval can lie far above the truth (docs/guide/identification.md).

    Parameters
    ----------
    w, v : array_like or list of array_like
        Records (N, dim w), (N, dim v), or lists for several experiments.
    dt : float
        Sample time (s).
    subsystem : Subsystem
        G.
    feedthrough : array, optional
        The known D₀ (default zero).
    n_lags : int, optional
        FIR length in samples (default the kernel estimate's, 30 s).
    n_draws : int
        Draws of the stand-in.
    level : float
        Level of the interval.
    seed : int
        The choice's seed (the draws use seed + 1).
    estimate : KernelEstimate, optional
        The least-squares FIR already made from these records (with this D₀); ``n_lags`` is then its own.

    Returns
    -------
    PerformancePrediction or None
        With no ensemble samples; :attr:`~.PerformancePrediction.stand_in_interval` is the prediction.  ``None``
        when the records give no least-squares FIR (too few equations per parameter, or too many parameters).
    """
    G = as_subsystem(subsystem)
    D0 = known_feedthrough(as_experiments(w, v, dt)[0], feedthrough)
    try:
        est = estimate if estimate is not None else least_squares_impulse_response(w, v, dt, n_lags=n_lags,
                                                                                     feedthrough=D0)  # fmt: skip
    except (IdentificationError, ResourceLimitError):
        return None
    ens = KernelEnsemble(estimate=est, bases=(), feedthrough=D0, dc_constraint=None, dc_test={}, tried=[])
    nc, _, pnc, _ = stand_in_table(G, [None], ens.stand_in(int(n_draws), np.random.default_rng(seed + 1), tail=False))
    return PerformancePrediction(label="none", level=float(level), samples=np.zeros(0), no_control=np.zeros(0),
                                 draws=np.zeros(0, dtype=int), preexisting=verdict_counts([]), loop=verdict_counts([]),
                                 stand_in=nc, stand_in_no_control=nc, stand_in_point=pnc,
                                 stand_in_point_no_control=pnc)  # fmt: skip


def _hold_response(omegas: np.ndarray, dt: float) -> np.ndarray:
    """sinc²(ω·dt/2), the first-order hold's frequency response (np.sinc(t) = sin(πt)/(πt); 1 at ω = 0)."""
    return np.sinc((omegas * dt / 2.0) / np.pi) ** 2


def _orders(orders, name: str) -> tuple[int, ...]:
    """``orders`` as a tuple of positive ints, or a ParameterError naming ``name``."""
    out = tuple(orders) if isinstance(orders, tuple | list | range | np.ndarray) else None
    if out is None or any(isinstance(r, bool) or not isinstance(r, int | np.integer) or r < 1 for r in out):
        raise ParameterError(f"{name} must be a sequence of positive integers (e.g. (10, 8, 6, 4)), got {orders!r}")
    return tuple(int(r) for r in out)


def _bases(est: KernelEstimate, G, basis_orders, max_order, dcc, hold: str, D0: np.ndarray, test: dict,
           reflect: bool = True):
    """The accepted bases (stable, and admissible with G) of ``basis_orders`` and the record of every try."""
    q, m = est.shape
    dt = est.dt
    L = est.n_lags
    tried, bases = [], []
    cap = int(max_order) if max_order is not None else max(basis_orders)
    for r in sorted({int(x) for x in basis_orders if int(x) <= cap} or {cap}, reverse=True):
        rows = min(default_horizon(L, r, min(q, m)), (L - 1) // 2)
        Ad, Bd, _ = era_markov(est.markov, r, rows)
        if reflect:
            Ad = _reflected(Ad)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                A, B, T, _, dropped = discrete_to_continuous(Ad, Bd, np.eye(Ad.shape[0]), np.zeros((Ad.shape[0], m)),
                                                             dt, hold=hold)  # fmt: skip
            except (RetrofitError, np.linalg.LinAlgError, ValueError) as exc:
                tried.append({"order": r, "accepted": False, "reason": f"no continuous-time basis ({exc})"})
                continue
        if A.shape[0] == 0:
            tried.append({"order": r, "accepted": False, "reason": "every mode dropped"})
            continue
        sa = spectral_abscissa(A)
        if not sa < 0:
            tried.append({"order": r, "accepted": False, "reason": f"posterior mean unstable (max Re λ = {sa:.3g})"})
            continue
        bs = Basis(order=r, Ad=Ad, Bd=Bd, A=A, B=B, T=T, pinv=np.linalg.pinv(_markov_basis(Ad, Bd, L), rcond=1e-10),
                   dropped=int(dropped))  # fmt: skip
        one = KernelEnsemble(estimate=est, bases=(bs,), feedthrough=D0, dc_constraint=dcc, dc_test=test, tried=[])
        if G is not None:
            try:
                pre = evaluate_loop(G, one.mean, None)
                status = pre.status if not pre.stable else "stable"
            except RetrofitError as exc:  # e.g. a DC gain the constraint cannot adjust
                status = f"not evaluated ({exc})"
            if status != "stable":
                tried.append({"order": r, "accepted": False,
                              "reason": f"pre-existing network with the posterior mean {status}"})
                continue
        tried.append({"order": r, "accepted": True, "reason": "stable" + (" and admissible" if G is not None else "")})
        bases.append(bs)
    return bases, tried


__all__ = [
    "BASIS_ORDERS",
    "DC_CONSTRAINTS",
    "DC_Z",
    "FALLBACK_BASIS_ORDERS",
    "Basis",
    "KernelEnsemble",
    "era_markov",
    "kernel_ensemble",
    "no_control_prediction",
]
