"""Module-controller design (eq. Jalp, H∞ and H2) and the retrofit and simple controllers built from it
(Theorem 3.3, eq. ssK; eq. worec).
"""
