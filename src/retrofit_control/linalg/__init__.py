"""Linear algebra below everything else: the LTI realization, modal forms, certified H∞ norms, stability
predicates, the SLICOT binding and BLAS thread pinning.  Imports nothing from the layers above.
"""
