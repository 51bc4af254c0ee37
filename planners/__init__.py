"""robonova.planners: gait generation and optimisation (installed from the repository's
``planners/`` as ``robonova.planners``; it uses the robot layers below it, never the reverse).

``params`` the gait parameters and presets, ``spline`` the thesis's cubic segment,
``footsteps`` a walk as a sequence of steps in any direction, ``walk`` the walk's task
trajectories, ``reach`` the legs' geometric bounds, ``plan`` task trajectories -> joints -> gait
table, ``casadi_model`` and ``optimize`` the CasADi/IPOPT
refinement (docs/gait.md, docs/optimizer.md).
"""
