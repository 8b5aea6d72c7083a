"""Frequency responses of the multi-operator identities, by dense solves.

The identities of claims B and C (docs/operators.md) compare two realizations of one transfer function on
41 frequencies, to 1e-9 relative.  :func:`frequency_response` solves ``(jω I − A) X = B`` once per frequency
(more accurate than the Hessenberg path of :meth:`~retrofit_control.linalg.lti.LTI.freqresp` on the
ill-conditioned loops of high-gain controllers: 4e-11 against 4e-9 relative on an α = 0.01 loop).

The loop's modal form ``A = V diag(λ) V⁻¹`` is at hand (its stability verdict computed it), and
``C V diag(1/(jω − λ)) V⁻¹ B + D`` costs p·n·m operations per frequency instead of a factorization; it is
not used because it is not accurate enough for these identities: on the quick study's α = 0.01 point
(N = 3, k_c = 4, bt8) the claim-C residuals come out at 1.0e-8 from modal forms against 6.1e-11 from dense
solves, although no eigenvector basis there has a condition number above 1.3e3 (the rounding of V⁻¹ enters
every residue; ``benchmarks/operators_floor.py --modal-responses``).  A response is computed once per loop instead
(:attr:`~retrofit_control.analysis.multi_loops.Combination.response`) and shared by claim C and the cross terms.
"""

from __future__ import annotations

import numpy as np

from retrofit_control.linalg.lti import LTI


def frequency_response(system: LTI, omega: np.ndarray) -> np.ndarray:
    """``system(jω)`` on ``omega`` by one dense solve per frequency, shape ``(len(omega), p, m)``.

    Slower than :meth:`~retrofit_control.linalg.lti.LTI.freqresp` (Hessenberg form, SLICOT TB05AD) but more
    accurate on the ill-conditioned loops of high-gain controllers (seen: 4e-9 against 4e-11 relative on an
    α = 0.01 loop), which is what the 1e-9 identities of claims B and C need.

    Parameters
    ----------
    system : LTI
        The system to evaluate.
    omega : numpy.ndarray
        Frequencies (rad/s); a scalar is one frequency.

    Returns
    -------
    numpy.ndarray
        Complex responses, one ``(p, m)`` matrix per frequency.
    """
    return np.stack([system.evaluate(1j * float(w)) for w in np.atleast_1d(omega)])


def response_change(a: np.ndarray, b: np.ndarray) -> float:
    """max_ω σ̄(a(jω) − b(jω)) / max(1, max_ω σ̄(b(jω))) of two sampled responses of the same shape.

    Parameters
    ----------
    a, b : numpy.ndarray
        Responses ``(len(omega), p, m)`` (:func:`frequency_response`).

    Returns
    -------
    float
    """
    a, b = np.asarray(a), np.asarray(b)
    scale = max(1.0, peak_gain(b))
    return peak_gain(a - b) / scale


def peak_gain(responses: np.ndarray) -> float:
    """max_ω σ̄(R(jω)) of sampled responses ``(len(omega), p, m)`` (one batched SVD; 0 for an empty sample).

    Parameters
    ----------
    responses : numpy.ndarray
        Complex responses, one ``(p, m)`` matrix per frequency.

    Returns
    -------
    float
    """
    R = np.asarray(responses)
    if R.size == 0:
        return 0.0
    return float(np.max(np.linalg.svd(R, compute_uv=False)))


def relative_response_change(a: LTI, b: LTI, omega: np.ndarray) -> float:
    """max_ω σ̄(a(jω) − b(jω)) / max(1, max_ω σ̄(b(jω))) on the grid ``omega`` (:func:`frequency_response`).

    Parameters
    ----------
    a, b : LTI
        Same input and output sizes.
    omega : numpy.ndarray
        Frequencies (rad/s).

    Returns
    -------
    float
    """
    return response_change(frequency_response(a, omega), frequency_response(b, omega))


__all__ = ["frequency_response", "peak_gain", "relative_response_change", "response_change"]
