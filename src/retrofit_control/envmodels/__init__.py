"""Approximate environment models Ḡ_apx (Section 4): reduction of a known Ḡ and identification from (w, v) data.
"""
