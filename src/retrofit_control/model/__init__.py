"""The network model and its partition (Section 2.1): :class:`Subsystem` G, :class:`Environment` Ḡ, their
sizes, the interconnections (pre-existing system, G⁺, Δ, closed loops), oscillator networks (dense and
sparse) and random admissible environments.
"""
