"""The truth plant: what the simulated rocket is and does, as numba kernels on plain arrays.

``kernel`` (6-DOF rigid body, RK4, the frame), ``actuator`` (gimballed nozzle),
``atmosphere`` (US 1976), ``wind``, ``thrust`` (Appendix A profiles), ``vehicle`` (mass
properties, aerodynamics), ``sensors`` (IMU and navigation errors), ``model`` (one
scenario's parameter vector and tables).
"""
