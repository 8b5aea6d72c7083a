"""Power-system models: a grid's data, power flow, DAE, linearization and the split at a generator.

* :mod:`.grid` — buses, branches, one-axis machines with AVR and PSS, impedance loads from CSV files
  (:func:`~.grid.load_grid`; the IEEE 68-bus system ships as ``"ieee68"``);
* :mod:`.network` — Y-bus and Newton–Raphson power flow, with the N−1 variant that holds one machine's
  operating point;
* :mod:`.dynamics` — the DAE x' = f(x, V, u), 0 = g(x, V) and its equilibrium (:func:`~.dynamics.operating_point`);
* :mod:`.linearize` — the analytic linearization with the network eliminated and
  :func:`~.linearize.split_at_generator`: G (the machine with AVR and PSS) and its environment Ḡ : w → v;
* :mod:`.reference` — where GUILDA's reference linearization is looked up (tests and benchmark only).

Documented in ``docs/power-systems.md``.
"""
