"""Reference values of the paper's network (issue 3), from an independent computation."""

import numpy as np
import pytest

from retrofit_control.analysis.evaluation import no_control_hinf
from retrofit_control.envmodels.reduction import balanced_truncation, modeling_error_hinf, static_model
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.model.interconnect import check_admissible, loop_matrices
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.hinf import design_hinf


@pytest.mark.parametrize(("kc", "ref"), [(1.0, 3.5317), (4.0, 2.5535), (10.0, 2.4774)])
def test_no_control_norm(kc, ref):
    net = paper_network(kc)
    assert no_control_hinf(net.subsystem, net.environment) == pytest.approx(ref, abs=1e-4)


def test_environment_norm_and_modeling_errors():
    net = paper_network(1.0)
    E = net.environment
    assert hinf_norm(E.as_lti()) == pytest.approx(1.3818, abs=1e-4)
    assert modeling_error_hinf(E, static_model(E).model) == pytest.approx(1.2912, abs=1e-4)
    assert modeling_error_hinf(E, balanced_truncation(E, 2).model) == pytest.approx(0.5391, abs=1e-4)
    assert modeling_error_hinf(E, balanced_truncation(E, 8).model) == pytest.approx(0.3173, abs=1e-4)


def test_single_zero_eigenvalue_unobservable_from_z():
    net = paper_network(1.0)
    A = loop_matrices(net.subsystem, net.environment)
    eig = np.linalg.eigvals(A)
    assert np.sum(np.abs(eig) < 1e-9) == 1
    adm = check_admissible(net.subsystem, net.environment)
    assert adm.admissible and adm.marginal.size == 1


def test_hinf_design_isolated():
    net = paper_network(1.0)
    K = design_hinf(net.subsystem, None, alpha=0.2)
    assert K.j_alpha == pytest.approx(0.93, abs=0.01)
