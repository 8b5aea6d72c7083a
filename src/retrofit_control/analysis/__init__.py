"""Closed loops and their verdicts: the cascade of Theorem 3.3, the bounds of Theorem 3.2, H∞ norms of the
loops, impulse responses (dense and sparse).
"""
