"""The benchmark suite behind ``retrofit bench``: our code against python-control baselines, measured in one process.
"""
