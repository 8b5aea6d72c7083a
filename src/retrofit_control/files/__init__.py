"""Files users give and get: case files, matrix files (``.npz``/``.mat``), identification data, and the
atomic writers every output goes through.
"""
