"""Dynamics of a planned motion: support polygons (``support``), the multibody ZMP (``zmp``)
and the joint torques with the ground reaction split between the feet (``torque``)."""
