"""``retrofit grid``: retrofit control of one generator of a power grid, its case files and its five studies.

One folder per thing a user runs (``retrofit grid <verb>``):

``export``  (:mod:`~retrofit_control.workflows.grid.export`)
    A grid split at one generator written as a case (``subsystem.npz``, ``environment.npz``, ``case.toml``);
    :mod:`~retrofit_control.workflows.grid.andes` does the same for a case read by ANDES (one ``case.toml``
    writer for both: :func:`~retrofit_control.workflows.grid.export.case_toml`).
``study/``, ``contingencies/``, ``events/``, ``modes/``, ``operators/``
    The studies, each in the shape of :class:`~retrofit_control.workflows.study.Study` and in the same five
    files: ``config.py`` (the frozen configuration, checked when built), ``tasks.py`` (the plan: stages of
    tasks), ``judge.py`` (the module-level function of one task that the workers run), ``results.py`` (the
    JSON-ready results) and ``__init__.py`` (``STUDY`` and the function users call:
    :func:`~retrofit_control.workflows.grid.study.run_study`,
    :func:`~retrofit_control.workflows.grid.contingencies.contingency_sweep`,
    :func:`~retrofit_control.workflows.grid.events.run_events`,
    :func:`~retrofit_control.workflows.grid.modes.grid_modes`,
    :func:`~retrofit_control.workflows.grid.operators.grid_operators`).  Their writers (figures, ``report.md``,
    ``results.json``) are in :mod:`retrofit_control.reporting` (``grid_report``, ``grid_events_report``, ...),
    the verbs in :mod:`retrofit_control.cli.grid`.

A new grid study is a new folder with the same five files.
"""
