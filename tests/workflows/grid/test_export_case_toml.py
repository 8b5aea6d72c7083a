"""The one ``case.toml`` writer of the grid exports (IEEE 68-bus and ANDES cases): every model kind, with and without
an actuator limit, parses as TOML and holds exactly the keys its kind takes, with the values given."""

import tomllib

from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.envmodels.reduction import GROUNDED_MARGIN
from retrofit_control.workflows.grid.export import MODEL_CHOICES, REDUCED_MODELS, _actuator_lines, case_toml

INTERFACE = ["", "[interface]", 'v = "polar"', "v0 = [1.0, 0.5]"]


@settings(max_examples=60, deadline=None)
@given(model=st.sampled_from(MODEL_CHOICES), order=st.integers(1, 60), method=st.sampled_from(["hinf", "h2"]),
       alpha=st.floats(1e-4, 10.0), limit=st.none() | st.floats(1e-3, 5.0), interface=st.booleans())  # fmt: skip
def test_case_toml_holds_the_keys_of_its_model_kind(model, order, method, alpha, limit, interface):
    actuator = None if limit is None else _actuator_lines(model, limit, None, None)
    text = case_toml(["# a header line", "# another"], model, order, method, alpha,
                     interface=INTERFACE if interface else (), actuator=actuator)  # fmt: skip
    assert text.startswith("# a header line\n# another\n\n[subsystem]\n") and text.endswith("\n")
    doc = tomllib.loads(text)
    assert doc["subsystem"] == {"file": "subsystem.npz"} and doc["environment"] == {"file": "environment.npz"}
    m = doc["model"]
    assert m["kind"] == model
    assert ("order" in m) == (model in (*REDUCED_MODELS, "identified"))
    if "order" in m:
        assert m["order"] == order
    assert ("margin" in m) == (model == "grounded")
    if model == "grounded":
        assert m["margin"] == float(f"{GROUNDED_MARGIN:g}")
    assert (m.get("file") == "data.npz") == (model == "identified")
    assert doc["module_controller"]["method"] == method
    assert abs(doc["module_controller"]["alpha"] - alpha) <= 1e-5 * alpha  # written with :g (6 digits)
    assert ("interface" in doc) == interface
    assert ("actuator" in doc) == (limit is not None)
    if limit is not None:
        assert doc["actuator"]["limit"] == limit
        assert doc["actuator"]["anti_windup"] == ("model_recovery" if model in ("grounded", "static") else "none")
