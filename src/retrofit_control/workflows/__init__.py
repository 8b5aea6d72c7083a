"""What the CLI verbs compute, with no file, plot or Markdown written: design and check from a case, the
reproduction sweep and its claims, the identification study, and the parallel runner.
"""
