"""The robot description, generated from the K-K table by `robonova urdf`: ``robonova.urdf``.

Installed as ``robonova.models`` so that the package reads this one committed file (see
``robonova.URDF_PATH``).
"""
