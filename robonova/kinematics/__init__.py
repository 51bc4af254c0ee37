"""Kinematics: the numpy-or-CasADi switch (``backend``), the K-K chains on either (``fk``),
the analytic IK (``ik``) and the joint-limit and singularity margins (``margins``)."""
