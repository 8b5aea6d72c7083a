"""Power-system models (issue 14): grid data, power flow, the DAE, its linearization and the split at a generator."""
