"""The benchmark suite behind ``retrofit bench``: our code against python-control baselines, measured in one process.

The cases live in :mod:`retrofit_control.bench.suite`; their names are here so that ``retrofit --help``
does not import the suite (and python-control with it).
"""

#: The benchmark cases, in the order they run.
CASES = (
    "hinf_synthesis", "hinf_norm_closed_loop", "hinf_norm_ill_conditioned", "sweep", "scale", "grid", "topologies",
    "verdicts", "antiwindup",
)
#: Cases run only when named with ``--cases`` (studies, minutes long; ``andes_grids`` needs the ``andes`` extra).
OPTIONAL_CASES = ("identification_table", "andes_grids")
