"""Judging tables: ``check`` (a table against thresholds: a typed ``Report``) and ``sweep``
(plan or optimise, then judge, every point of a parameter grid)."""
